#include "jp/render/png_encoder.h"

#include <zlib.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace jp::render {

namespace {

void put_u32(std::string& out, uint32_t v) {
  out.push_back(static_cast<char>(v >> 24));
  out.push_back(static_cast<char>(v >> 16));
  out.push_back(static_cast<char>(v >> 8));
  out.push_back(static_cast<char>(v));
}

void put_chunk(std::string& out, const char type[4], const std::string& data) {
  put_u32(out, static_cast<uint32_t>(data.size()));
  const size_t type_at = out.size();
  out.append(type, 4);
  out += data;
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(out.data() + type_at),
                          static_cast<uInt>(data.size() + 4));
  put_u32(out, static_cast<uint32_t>(crc));
}

}  // namespace

Expected<std::string> encode_png(cairo_surface_t* surface, int compression_level) {
  const cairo_format_t format = cairo_image_surface_get_format(surface);
  if (format != CAIRO_FORMAT_ARGB32 && format != CAIRO_FORMAT_RGB24) {
    return Error{"PNG encoding supports ARGB32 and RGB24 surfaces only"};
  }
  cairo_surface_flush(surface);
  const int width = cairo_image_surface_get_width(surface);
  const int height = cairo_image_surface_get_height(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const unsigned char* data = cairo_image_surface_get_data(surface);
  const auto pixel = [&](int x, int y) {
    uint32_t v;
    std::memcpy(&v, data + static_cast<size_t>(y) * stride + static_cast<size_t>(x) * 4, 4);
    return v;  // native-endian 0xAARRGGBB, premultiplied
  };
  bool opaque = true;
  if (format == CAIRO_FORMAT_ARGB32) {
    for (int y = 0; y < height && opaque; ++y) {
      for (int x = 0; x < width; ++x) {
        if ((pixel(x, y) >> 24) != 0xff) {
          opaque = false;
          break;
        }
      }
    }
  }
  const size_t channels = opaque ? 3 : 4;
  const size_t row_bytes = static_cast<size_t>(width) * channels;

  // Rows in PNG byte order, each after its filter byte. The filter of each row is the one of
  // None, Sub and Up with the smallest sum of absolute residuals (the heuristic the PNG
  // specification suggests; Paeth doubled the time for 0.1 % smaller figures).
  std::vector<uint8_t> raw((row_bytes + 1) * static_cast<size_t>(height));
  std::vector<uint8_t> prev(row_bytes, 0);
  std::vector<uint8_t> row(row_bytes);
  std::array<std::vector<uint8_t>, 3> filtered;
  for (auto& f : filtered) f.resize(row_bytes);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const uint32_t v = pixel(x, y);
      const uint32_t a = format == CAIRO_FORMAT_RGB24 ? 0xff : v >> 24;
      uint8_t* p = row.data() + static_cast<size_t>(x) * channels;
      for (int c = 0; c < 3; ++c) {
        const uint32_t premultiplied = (v >> (16 - 8 * c)) & 0xff;
        p[c] = a == 0 ? 0 : static_cast<uint8_t>((premultiplied * 255 + a / 2) / a);
      }
      if (!opaque) p[3] = static_cast<uint8_t>(a);
    }
    std::array<uint64_t, 3> cost = {0, 0, 0};
    for (size_t i = 0; i < row_bytes; ++i) {
      const int left = i >= channels ? row[i - channels] : 0;
      filtered[0][i] = row[i];
      filtered[1][i] = static_cast<uint8_t>(row[i] - left);
      filtered[2][i] = static_cast<uint8_t>(row[i] - prev[i]);
      for (size_t f = 0; f < 3; ++f) {
        cost[f] += static_cast<uint64_t>(std::abs(static_cast<int8_t>(filtered[f][i])));
      }
    }
    size_t best = 0;
    for (size_t f = 1; f < 3; ++f) {
      if (cost[f] < cost[best]) best = f;
    }
    uint8_t* out = raw.data() + static_cast<size_t>(y) * (row_bytes + 1);
    out[0] = static_cast<uint8_t>(best);  // PNG filter types 0, 1, 2: None, Sub, Up
    std::memcpy(out + 1, filtered[best].data(), row_bytes);
    prev.swap(row);
  }

  uLongf compressed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string compressed(compressed_size, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(compressed.data()), &compressed_size,
                           raw.data(), static_cast<uLong>(raw.size()), compression_level);
  if (rc != Z_OK) return Error{"PNG encoding: zlib failed (" + std::to_string(rc) + ")"};
  compressed.resize(compressed_size);

  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string header;
  put_u32(header, static_cast<uint32_t>(width));
  put_u32(header, static_cast<uint32_t>(height));
  header.push_back(8);                          // bit depth
  header.push_back(opaque ? 2 : 6);             // colour type: RGB or RGBA
  header.append(std::string("\0\0\0", 3));      // deflate, adaptive filtering, no interlace
  put_chunk(png, "IHDR", header);
  put_chunk(png, "IDAT", compressed);
  put_chunk(png, "IEND", {});
  return png;
}

}  // namespace jp::render
