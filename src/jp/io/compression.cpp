#include "jp/io/compression.h"

#include <snappy.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>

namespace jp::io {

namespace {

// Pages up to this size are always accepted; larger ones must not claim a compression ratio
// above kMaxRatio (deflate cannot exceed ~1032:1; zstd can, but only for pathological data).
constexpr size_t kAlwaysAcceptedSize = size_t{1} << 20;
constexpr size_t kMaxRatio = 4096;

Status check_plausible_size(Codec codec, size_t input_size, size_t expected_size) {
  if (expected_size > kAlwaysAcceptedSize && expected_size / kMaxRatio > input_size) {
    return Status::error(std::string(to_string(codec)) + " page of " + std::to_string(input_size) +
                         " bytes claims an implausible " + std::to_string(expected_size) +
                         " bytes uncompressed");
  }
  return Status::ok();
}

// First allocation for a streaming inflater: what the input can plausibly produce, grown on
// demand up to expected_size.
size_t initial_capacity(size_t input_size, size_t expected_size) {
  return std::min(expected_size, input_size * 8 + 4096);
}

Status size_mismatch(Codec codec, size_t actual, size_t expected) {
  return Status::error(std::string(to_string(codec)) + " data decompresses to " +
                       std::to_string(actual) + " bytes, page header says " +
                       std::to_string(expected));
}

Status size_too_large(Codec codec, size_t expected) {
  return Status::error(std::string(to_string(codec)) +
                       " data decompresses to more than the page header's " +
                       std::to_string(expected) + " bytes");
}

Status decompress_snappy(std::span<const uint8_t> input, size_t expected_size,
                         std::vector<uint8_t>* output) {
  const char* data = reinterpret_cast<const char*>(input.data());
  size_t length = 0;
  if (!snappy::GetUncompressedLength(data, input.size(), &length)) {
    return Status::error("corrupt SNAPPY data (bad length header)");
  }
  if (length != expected_size) return size_mismatch(Codec::kSnappy, length, expected_size);
  // Validation walks the tags without writing, so a corrupt block never costs an allocation
  // of the size it claims.
  if (!snappy::IsValidCompressedBuffer(data, input.size())) {
    return Status::error("corrupt SNAPPY data");
  }
  output->resize(length);
  if (length > 0 &&
      !snappy::RawUncompress(data, input.size(), reinterpret_cast<char*>(output->data()))) {
    return Status::error("corrupt SNAPPY data");
  }
  return Status::ok();
}

Status decompress_gzip(std::span<const uint8_t> input, size_t expected_size,
                       std::vector<uint8_t>* output) {
  z_stream stream;
  std::memset(&stream, 0, sizeof(stream));
  // 15 + 32: maximum window, autodetect a gzip or zlib header.
  if (inflateInit2(&stream, 15 + 32) != Z_OK) return Status::error("cannot initialise zlib");
  std::unique_ptr<z_stream, int (*)(z_stream*)> guard(&stream, &inflateEnd);
  // One byte beyond the expected size tells "too much data" from "exactly right".
  const size_t limit = expected_size + 1;
  output->resize(initial_capacity(input.size(), limit));
  stream.next_in = const_cast<Bytef*>(input.data());
  stream.avail_in = static_cast<uInt>(input.size());
  size_t produced = 0;
  bool ended = false;
  while (true) {
    if (produced == output->size()) {
      if (output->size() == limit) return size_too_large(Codec::kGzip, expected_size);
      output->resize(std::min(limit, std::max<size_t>(output->size() * 2, 4096)));
    }
    stream.next_out = output->data() + produced;
    stream.avail_out = static_cast<uInt>(output->size() - produced);
    const int rc = inflate(&stream, Z_NO_FLUSH);
    produced = output->size() - stream.avail_out;
    if (rc == Z_STREAM_END) {
      if (stream.avail_in == 0) {
        ended = true;
        break;
      }
      // Concatenated gzip members are legal; go on with the next one.
      if (inflateReset(&stream) != Z_OK) return Status::error("corrupt GZIP data");
      continue;
    }
    if (rc != Z_OK && rc != Z_BUF_ERROR) {
      return Status::error(std::string("corrupt GZIP data") +
                           (stream.msg != nullptr ? std::string(" (") + stream.msg + ")" : ""));
    }
    // Input ends inside the stream, or inflate cannot progress with room left to write.
    if (stream.avail_out > 0 && (stream.avail_in == 0 || rc == Z_BUF_ERROR)) break;
  }
  if (!ended) return Status::error("truncated GZIP data");
  if (produced != expected_size) return size_mismatch(Codec::kGzip, produced, expected_size);
  output->resize(produced);
  return Status::ok();
}

Status decompress_zstd(std::span<const uint8_t> input, size_t expected_size,
                       std::vector<uint8_t>* output) {
  std::unique_ptr<ZSTD_DStream, size_t (*)(ZSTD_DStream*)> stream(ZSTD_createDStream(),
                                                                  &ZSTD_freeDStream);
  if (!stream) return Status::error("cannot initialise zstd");
  ZSTD_initDStream(stream.get());
  const size_t limit = expected_size + 1;
  output->resize(initial_capacity(input.size(), limit));
  ZSTD_inBuffer in{input.data(), input.size(), 0};
  size_t produced = 0;
  bool ended = false;
  while (true) {
    if (produced == output->size()) {
      if (output->size() == limit) return size_too_large(Codec::kZstd, expected_size);
      output->resize(std::min(limit, std::max<size_t>(output->size() * 2, 4096)));
    }
    ZSTD_outBuffer out{output->data(), output->size(), produced};
    const size_t rc = ZSTD_decompressStream(stream.get(), &out, &in);
    if (ZSTD_isError(rc)) {
      return Status::error(std::string("corrupt ZSTD data (") + ZSTD_getErrorName(rc) + ")");
    }
    produced = out.pos;
    if (rc == 0 && in.pos == in.size) {  // the last frame is complete and flushed
      ended = true;
      break;
    }
    if (in.pos == in.size && out.pos < out.size) break;  // input ends inside a frame
  }
  if (!ended) return Status::error("truncated ZSTD data");
  if (produced != expected_size) return size_mismatch(Codec::kZstd, produced, expected_size);
  output->resize(produced);
  return Status::ok();
}

}  // namespace

bool is_supported_codec(Codec codec) {
  return codec == Codec::kUncompressed || codec == Codec::kSnappy || codec == Codec::kGzip ||
         codec == Codec::kZstd;
}

Status decompress(Codec codec, std::span<const uint8_t> input, size_t expected_size,
                  std::vector<uint8_t>* output) {
  switch (codec) {
    case Codec::kUncompressed:
      if (input.size() != expected_size) {
        return Status::error("uncompressed page of " + std::to_string(input.size()) +
                             " bytes, page header says " + std::to_string(expected_size));
      }
      output->assign(input.begin(), input.end());
      return Status::ok();
    case Codec::kSnappy:
      return decompress_snappy(input, expected_size, output);
    case Codec::kGzip: {
      Status plausible = check_plausible_size(codec, input.size(), expected_size);
      if (!plausible) return plausible;
      return decompress_gzip(input, expected_size, output);
    }
    case Codec::kZstd: {
      Status plausible = check_plausible_size(codec, input.size(), expected_size);
      if (!plausible) return plausible;
      return decompress_zstd(input, expected_size, output);
    }
    default:
      return Status::error("unsupported codec " + std::string(to_string(codec)) + " (" +
                           std::to_string(static_cast<int32_t>(codec)) + ")");
  }
}

Status compress(Codec codec, std::span<const uint8_t> input, std::vector<uint8_t>* output) {
  switch (codec) {
    case Codec::kUncompressed:
      output->assign(input.begin(), input.end());
      return Status::ok();
    case Codec::kSnappy: {
      output->resize(snappy::MaxCompressedLength(input.size()));
      size_t length = 0;
      snappy::RawCompress(reinterpret_cast<const char*>(input.data()), input.size(),
                          reinterpret_cast<char*>(output->data()), &length);
      output->resize(length);
      return Status::ok();
    }
    case Codec::kGzip: {
      z_stream stream;
      std::memset(&stream, 0, sizeof(stream));
      // 15 + 16: gzip header, as the Parquet spec requires for GZIP.
      if (deflateInit2(&stream, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8,
                       Z_DEFAULT_STRATEGY) != Z_OK) {
        return Status::error("cannot initialise zlib");
      }
      std::unique_ptr<z_stream, int (*)(z_stream*)> guard(&stream, &deflateEnd);
      output->resize(deflateBound(&stream, static_cast<uLong>(input.size())) + 32);
      stream.next_in = const_cast<Bytef*>(input.data());
      stream.avail_in = static_cast<uInt>(input.size());
      stream.next_out = output->data();
      stream.avail_out = static_cast<uInt>(output->size());
      if (deflate(&stream, Z_FINISH) != Z_STREAM_END)
        return Status::error("GZIP compression failed");
      output->resize(stream.total_out);
      return Status::ok();
    }
    case Codec::kZstd: {
      output->resize(ZSTD_compressBound(input.size()));
      const size_t length =
          ZSTD_compress(output->data(), output->size(), input.data(), input.size(), 3);
      if (ZSTD_isError(length)) {
        return Status::error(std::string("ZSTD compression failed: ") + ZSTD_getErrorName(length));
      }
      output->resize(length);
      return Status::ok();
    }
    default:
      return Status::error("unsupported codec " + std::string(to_string(codec)));
  }
}

}  // namespace jp::io
