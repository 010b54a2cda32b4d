// Page codecs: round trips for every supported codec, exact-size enforcement, corrupt and
// truncated input, implausible claimed sizes, gzip/zlib header autodetection.
#include "jp/io/compression.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <string>

namespace jp::io {
namespace {

std::vector<uint8_t> sample(size_t size) {
  std::vector<uint8_t> bytes(size);
  for (size_t i = 0; i < size; ++i) bytes[i] = static_cast<uint8_t>((i * 7 + i / 100) % 251);
  return bytes;
}

class CodecTest : public ::testing::TestWithParam<Codec> {};

TEST_P(CodecTest, RoundTrips) {
  for (const size_t size : {size_t{0}, size_t{1}, size_t{1000}, size_t{300000}}) {
    const std::vector<uint8_t> input = sample(size);
    std::vector<uint8_t> compressed;
    ASSERT_TRUE(compress(GetParam(), input, &compressed).is_ok());
    std::vector<uint8_t> output;
    Status status = decompress(GetParam(), compressed, input.size(), &output);
    ASSERT_TRUE(status.is_ok()) << status.message();
    EXPECT_EQ(output, input);
  }
}

TEST_P(CodecTest, WrongExpectedSizeIsAnError) {
  const std::vector<uint8_t> input = sample(5000);
  std::vector<uint8_t> compressed;
  ASSERT_TRUE(compress(GetParam(), input, &compressed).is_ok());
  std::vector<uint8_t> output;
  EXPECT_FALSE(decompress(GetParam(), compressed, input.size() - 1, &output).is_ok());
  EXPECT_FALSE(decompress(GetParam(), compressed, input.size() + 1, &output).is_ok());
}

TEST(Compression, TruncatedOrCorruptInputIsAnError) {
  for (const Codec codec : {Codec::kSnappy, Codec::kGzip, Codec::kZstd}) {
    SCOPED_TRACE(std::string(to_string(codec)));
    const std::vector<uint8_t> input = sample(20000);
    std::vector<uint8_t> compressed;
    ASSERT_TRUE(compress(codec, input, &compressed).is_ok());
    std::vector<uint8_t> output;
    const std::vector<uint8_t> truncated(compressed.begin(),
                                         compressed.begin() + compressed.size() / 2);
    EXPECT_FALSE(decompress(codec, truncated, input.size(), &output).is_ok());
    const std::vector<uint8_t> garbage(compressed.size(), 0xff);
    EXPECT_FALSE(decompress(codec, garbage, input.size(), &output).is_ok());
  }
}

INSTANTIATE_TEST_SUITE_P(Codecs, CodecTest,
                         ::testing::Values(Codec::kUncompressed, Codec::kSnappy, Codec::kGzip,
                                           Codec::kZstd),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(Compression, SnappyLengthHeaderMustMatchThePageHeader) {
  std::vector<uint8_t> compressed;
  ASSERT_TRUE(compress(Codec::kSnappy, sample(100), &compressed).is_ok());
  std::vector<uint8_t> output;
  Status status = decompress(Codec::kSnappy, compressed, 2000000000, &output);
  ASSERT_FALSE(status.is_ok());
  EXPECT_NE(status.message().find("page header says 2000000000"), std::string::npos)
      << status.message();
  EXPECT_LT(output.capacity(), size_t{1} << 20);  // nothing was allocated for the claim
}

TEST(Compression, ImplausibleGzipAndZstdSizesAreRejected) {
  for (const Codec codec : {Codec::kGzip, Codec::kZstd}) {
    std::vector<uint8_t> compressed;
    ASSERT_TRUE(compress(codec, sample(10), &compressed).is_ok());
    std::vector<uint8_t> output;
    Status status = decompress(codec, compressed, size_t{1} << 31, &output);
    ASSERT_FALSE(status.is_ok());
    EXPECT_NE(status.message().find("implausible"), std::string::npos) << status.message();
  }
}

TEST(Compression, GzipAlsoAcceptsZlibStreams) {
  const std::vector<uint8_t> input = sample(4000);
  uLongf length = compressBound(static_cast<uLong>(input.size()));
  std::vector<uint8_t> zlib_stream(length);
  ASSERT_EQ(
      compress2(zlib_stream.data(), &length, input.data(), static_cast<uLong>(input.size()), 6),
      Z_OK);
  zlib_stream.resize(length);
  std::vector<uint8_t> output;
  Status status = decompress(Codec::kGzip, zlib_stream, input.size(), &output);
  ASSERT_TRUE(status.is_ok()) << status.message();
  EXPECT_EQ(output, input);
}

TEST(Compression, GzipConcatenatedMembers) {
  const std::vector<uint8_t> first = sample(1000);
  const std::vector<uint8_t> second = sample(3000);
  std::vector<uint8_t> a;
  std::vector<uint8_t> b;
  ASSERT_TRUE(compress(Codec::kGzip, first, &a).is_ok());
  ASSERT_TRUE(compress(Codec::kGzip, second, &b).is_ok());
  a.insert(a.end(), b.begin(), b.end());
  std::vector<uint8_t> output;
  ASSERT_TRUE(decompress(Codec::kGzip, a, first.size() + second.size(), &output).is_ok());
  std::vector<uint8_t> expected = first;
  expected.insert(expected.end(), second.begin(), second.end());
  EXPECT_EQ(output, expected);
}

TEST(Compression, UnsupportedCodecsAreNamed) {
  std::vector<uint8_t> output;
  for (const Codec codec : {Codec::kLz4, Codec::kLzo, Codec::kBrotli, Codec::kLz4Raw}) {
    EXPECT_FALSE(is_supported_codec(codec));
    Status status = decompress(codec, sample(10), 10, &output);
    ASSERT_FALSE(status.is_ok());
    EXPECT_NE(status.message().find(std::string(to_string(codec))), std::string::npos)
        << status.message();
  }
}

}  // namespace
}  // namespace jp::io
