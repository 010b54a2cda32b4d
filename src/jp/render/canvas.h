// A Cairo drawing surface in pixels: an in-memory image (ARGB32, written as PNG) or a vector
// SVG document, chosen from the output file's extension.
#pragma once

#include <cairo.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "jp/core/status.h"

namespace jp::render {

enum class CanvasFormat { kPng, kSvg };

// The format for an output path: ".png" or ".svg" (case-insensitive), else an error naming it.
Expected<CanvasFormat> format_for_path(const std::filesystem::path& path);

// 8-bit straight (non-premultiplied) colour of one pixel.
struct Pixel {
  uint8_t r = 0;
  uint8_t g = 0;
  uint8_t b = 0;
  uint8_t a = 0;
};

class Canvas {
 public:
  // Largest accepted side, so a mistyped --size cannot allocate gigabytes.
  static constexpr int kMaxSide = 16384;

  // An in-memory image canvas (PNG output). Sizes must be in [1, kMaxSide].
  static Expected<Canvas> image(int width, int height);
  // A canvas that writes to `path` (format from the extension) when finish() is called.
  static Expected<Canvas> for_file(const std::filesystem::path& path, int width, int height);

  Canvas(Canvas&&) noexcept;
  Canvas& operator=(Canvas&&) noexcept;
  ~Canvas();

  int width() const { return width_; }
  int height() const { return height_; }
  CanvasFormat format() const { return format_; }
  cairo_t* cr() const { return cr_; }

  // The pixel at (x, y) of an image canvas (a contract error for SVG or outside the image).
  Pixel pixel(int x, int y) const;

  // Flushes the drawing and, for file canvases, writes the file: a PNG through a temporary file
  // renamed over `path`; an SVG when the surface finishes. Errors name the file and the cause.
  Status finish();
  // Writes an image canvas as PNG to `path` (independent of for_file()).
  Status write_png(const std::filesystem::path& path) const;

 private:
  Canvas(cairo_surface_t* surface, int width, int height, CanvasFormat format,
         std::filesystem::path path);
  void release();

  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
  int width_ = 0;
  int height_ = 0;
  CanvasFormat format_ = CanvasFormat::kPng;
  std::filesystem::path path_;  // empty for in-memory canvases
  std::unique_ptr<std::string> svg_bytes_;  // the SVG stream's sink (stable address across moves)
  bool finished_ = false;
};

}  // namespace jp::render
