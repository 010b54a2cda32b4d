// RLE / bit-packed hybrid: every bit width 0..32 through encoder and decoder, hand-built runs
// as the spec defines them, pyarrow's runs that decode past num_values, truncation and
// malformed runs.
#include <gtest/gtest.h>

#include <random>

#include "jp/io/rle_hybrid_decoder.h"
#include "jp/io/rle_hybrid_encoder.h"

namespace jp::io {
namespace {

std::vector<uint32_t> random_values(int bit_width, size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<uint32_t> values(count);
  const uint64_t limit = bit_width == 0 ? 1 : (uint64_t{1} << bit_width);
  for (size_t i = 0; i < count; ++i) {
    // Mix long repeats (RLE runs) with noise (bit-packed runs).
    if (i > 0 && (i / 37) % 3 == 0) {
      values[i] = values[i - 1];
    } else {
      values[i] = static_cast<uint32_t>(rng() % limit);
    }
  }
  return values;
}

class RleHybridWidth : public ::testing::TestWithParam<int> {};

TEST_P(RleHybridWidth, RoundTripsMixedRuns) {
  const int bit_width = GetParam();
  for (const size_t count :
       {size_t{0}, size_t{1}, size_t{7}, size_t{8}, size_t{9}, size_t{1000}, size_t{5003}}) {
    const std::vector<uint32_t> values = random_values(bit_width, count, 17 + bit_width);
    std::vector<uint8_t> bytes;
    RleHybridEncoder(bit_width).encode(std::span<const uint32_t>(values), &bytes);
    RleHybridDecoder decoder(bytes, bit_width);
    std::vector<uint32_t> decoded(count);
    ASSERT_TRUE(decoder.decode(decoded.data(), count)) << decoder.error();
    EXPECT_EQ(decoded, values) << "bit width " << bit_width << ", " << count << " values";
  }
}

TEST_P(RleHybridWidth, DecodesInArbitraryPieces) {
  const int bit_width = GetParam();
  const std::vector<uint32_t> values = random_values(bit_width, 2000, 99);
  std::vector<uint8_t> bytes;
  RleHybridEncoder(bit_width).encode(std::span<const uint32_t>(values), &bytes);
  RleHybridDecoder decoder(bytes, bit_width);
  std::vector<uint32_t> decoded;
  size_t piece = 1;
  while (decoded.size() < values.size()) {
    const size_t take = std::min(piece, values.size() - decoded.size());
    const size_t at = decoded.size();
    decoded.resize(at + take);
    ASSERT_TRUE(decoder.decode(decoded.data() + at, take)) << decoder.error();
    piece = piece * 3 % 17 + 1;
  }
  EXPECT_EQ(decoded, values);
}

INSTANTIATE_TEST_SUITE_P(AllWidths, RleHybridWidth, ::testing::Range(0, 33));

TEST(RleHybrid, HandBuiltRleRun) {
  // Header 4868 = 2434 << 1 (RLE run of 2434), value 1 in one byte: fastparquet's def levels.
  const std::vector<uint8_t> bytes = {0x84, 0x26, 0x01};
  RleHybridDecoder decoder(bytes, 1);
  std::vector<uint8_t> levels(2434, 7);
  ASSERT_TRUE(decoder.decode(levels.data(), levels.size())) << decoder.error();
  EXPECT_EQ(std::count(levels.begin(), levels.end(), 1), 2434);
}

TEST(RleHybrid, HandBuiltBitPackedRunFromTheSpec) {
  // The spec's example: values 0..7 at bit width 3, one group: header (1 << 1) | 1.
  const std::vector<uint8_t> bytes = {0x03, 0x88, 0xc6, 0xfa};
  RleHybridDecoder decoder(bytes, 3);
  std::vector<uint32_t> values(8);
  ASSERT_TRUE(decoder.decode(values.data(), 8)) << decoder.error();
  EXPECT_EQ(values, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5, 6, 7}));
}

TEST(RleHybrid, RunsPastNumValuesStopWhereAsked) {
  // pyarrow pads the last bit-packed group: 2 groups (16 values) hold only 10 real ones.
  std::vector<uint32_t> values = {1, 2, 3, 4, 5, 6, 7, 0, 1, 2};
  std::vector<uint8_t> bytes;
  RleHybridEncoder(3).encode(std::span<const uint32_t>(values), &bytes);
  ASSERT_EQ(bytes[0], 0x05);  // 2 groups, bit-packed
  RleHybridDecoder decoder(bytes, 3);
  std::vector<uint32_t> decoded(10);
  ASSERT_TRUE(decoder.decode(decoded.data(), 10));
  EXPECT_EQ(decoded, values);
  // An RLE run longer than needed: also fine.
  const std::vector<uint8_t> long_run = {0xc8, 0x01, 0x05};  // 100 x value 5
  RleHybridDecoder rle(long_run, 3);
  std::vector<uint32_t> three(3);
  ASSERT_TRUE(rle.decode(three.data(), 3));
  EXPECT_EQ(three, (std::vector<uint32_t>{5, 5, 5}));
}

TEST(RleHybrid, RunningOutOfRunsIsAnError) {
  const std::vector<uint8_t> bytes = {0x10, 0x01};  // RLE run of 8
  RleHybridDecoder decoder(bytes, 1);
  std::vector<uint8_t> values(9);
  EXPECT_FALSE(decoder.decode(values.data(), 9));
  EXPECT_STRNE(decoder.error(), "no error");
}

TEST(RleHybrid, TruncatedBitPackedRunYieldsOnlyCompleteValues) {
  // Claims 4 groups of width 8 (32 bytes) but holds 5 bytes: 5 values are usable.
  const std::vector<uint8_t> bytes = {0x09, 10, 11, 12, 13, 14};
  RleHybridDecoder decoder(bytes, 8);
  std::vector<uint32_t> values(5);
  ASSERT_TRUE(decoder.decode(values.data(), 5)) << decoder.error();
  EXPECT_EQ(values, (std::vector<uint32_t>{10, 11, 12, 13, 14}));
  uint32_t more = 0;
  EXPECT_FALSE(decoder.decode(&more, 1));
}

TEST(RleHybrid, RleValueWiderThanBitWidthIsAnError) {
  const std::vector<uint8_t> bytes = {0x10, 0x05};  // value 5 at bit width 2
  RleHybridDecoder decoder(bytes, 2);
  std::vector<uint32_t> values(8);
  EXPECT_FALSE(decoder.decode(values.data(), 8));
}

TEST(RleHybrid, BitWidthAbove32IsAnError) {
  const std::vector<uint8_t> bytes = {0x10, 0, 0, 0, 0, 0};
  RleHybridDecoder decoder(bytes, 33);
  uint32_t value = 0;
  EXPECT_FALSE(decoder.decode(&value, 1));
}

TEST(RleHybrid, ValueTypeTooNarrowIsAnError) {
  const std::vector<uint8_t> bytes = {0x10, 0x01, 0x00};
  RleHybridDecoder decoder(bytes, 9);
  uint8_t value = 0;
  EXPECT_FALSE(decoder.decode(&value, 1));
}

TEST(RleHybrid, Width32ExtremeValues) {
  const std::vector<uint32_t> values = {0xffffffffu, 0, 0x80000000u, 1, 0xdeadbeefu, 7, 8, 9, 10};
  std::vector<uint8_t> bytes;
  RleHybridEncoder(32).encode(std::span<const uint32_t>(values), &bytes);
  RleHybridDecoder decoder(bytes, 32);
  std::vector<uint32_t> decoded(values.size());
  ASSERT_TRUE(decoder.decode(decoded.data(), decoded.size()));
  EXPECT_EQ(decoded, values);
}

TEST(RleHybrid, EncoderUsesRleRunsForRepeats) {
  const std::vector<uint32_t> values(10000, 3);
  std::vector<uint8_t> bytes;
  RleHybridEncoder(2).encode(std::span<const uint32_t>(values), &bytes);
  EXPECT_EQ(bytes, (std::vector<uint8_t>{0xa0, 0x9c, 0x01, 0x03}));  // 10000 << 1, value 3
}

TEST(RleHybrid, BitWidthFor) {
  EXPECT_EQ(RleHybridEncoder::bit_width_for(0), 0);
  EXPECT_EQ(RleHybridEncoder::bit_width_for(1), 1);
  EXPECT_EQ(RleHybridEncoder::bit_width_for(2), 2);
  EXPECT_EQ(RleHybridEncoder::bit_width_for(255), 8);
  EXPECT_EQ(RleHybridEncoder::bit_width_for(256), 9);
  EXPECT_EQ(RleHybridEncoder::bit_width_for(0xffffffffu), 32);
}

}  // namespace
}  // namespace jp::io
