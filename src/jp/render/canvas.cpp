#include "jp/render/canvas.h"

#include <cairo-svg.h>

#include <algorithm>
#include <cctype>
#include <utility>

#include "jp/core/check.h"
#include "jp/core/file_util.h"
#include "jp/render/png_encoder.h"

namespace jp::render {

namespace {

cairo_status_t append_to_string(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

Status check_size(int width, int height) {
  if (width < 1 || height < 1 || width > Canvas::kMaxSide || height > Canvas::kMaxSide) {
    return Error{"canvas size " + std::to_string(width) + "x" + std::to_string(height) +
                 " outside 1.." + std::to_string(Canvas::kMaxSide) + " pixels"};
  }
  return Status::ok();
}

}  // namespace

Expected<CanvasFormat> format_for_path(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".png") return CanvasFormat::kPng;
  if (ext == ".svg") return CanvasFormat::kSvg;
  return Error{path.string() + ": unsupported figure format '" + ext + "' (use .png or .svg)"};
}

Canvas::Canvas(cairo_surface_t* surface, int width, int height, CanvasFormat format,
               std::filesystem::path path)
    : surface_(surface),
      cr_(cairo_create(surface)),
      width_(width),
      height_(height),
      format_(format),
      path_(std::move(path)) {}

Canvas::Canvas(Canvas&& other) noexcept
    : surface_(std::exchange(other.surface_, nullptr)),
      cr_(std::exchange(other.cr_, nullptr)),
      width_(other.width_),
      height_(other.height_),
      format_(other.format_),
      path_(std::move(other.path_)),
      svg_bytes_(std::move(other.svg_bytes_)),
      finished_(other.finished_) {}

Canvas& Canvas::operator=(Canvas&& other) noexcept {
  if (this != &other) {
    release();
    surface_ = std::exchange(other.surface_, nullptr);
    cr_ = std::exchange(other.cr_, nullptr);
    width_ = other.width_;
    height_ = other.height_;
    format_ = other.format_;
    path_ = std::move(other.path_);
    svg_bytes_ = std::move(other.svg_bytes_);
    finished_ = other.finished_;
  }
  return *this;
}

Canvas::~Canvas() { release(); }

void Canvas::release() {
  if (cr_ != nullptr) cairo_destroy(cr_);
  if (surface_ != nullptr) cairo_surface_destroy(surface_);
  cr_ = nullptr;
  surface_ = nullptr;
}

Expected<Canvas> Canvas::image(int width, int height) {
  JP_RETURN_IF_ERROR(check_size(width, height));
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width, height);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    const std::string cause = cairo_status_to_string(cairo_surface_status(surface));
    cairo_surface_destroy(surface);
    return Error{"cannot create a " + std::to_string(width) + "x" + std::to_string(height) +
                 " image: " + cause};
  }
  return Canvas(surface, width, height, CanvasFormat::kPng, {});
}

Expected<Canvas> Canvas::for_file(const std::filesystem::path& path, int width, int height) {
  JP_ASSIGN_OR_RETURN(const CanvasFormat format, format_for_path(path));
  JP_RETURN_IF_ERROR(check_size(width, height).with_context(path.string()));
  if (format == CanvasFormat::kPng) {
    JP_ASSIGN_OR_RETURN(Canvas canvas, image(width, height));
    canvas.path_ = path;
    return canvas;
  }
  auto bytes = std::make_unique<std::string>();
  cairo_surface_t* surface =
      cairo_svg_surface_create_for_stream(append_to_string, bytes.get(), width, height);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    const std::string cause = cairo_status_to_string(cairo_surface_status(surface));
    cairo_surface_destroy(surface);
    return Error{path.string() + ": cannot create an SVG surface: " + cause};
  }
  // Pixels as the document unit, so the SVG and PNG of one figure have the same size.
  cairo_svg_surface_set_document_unit(surface, CAIRO_SVG_UNIT_PX);
  Canvas canvas(surface, width, height, CanvasFormat::kSvg, path);
  canvas.svg_bytes_ = std::move(bytes);
  return canvas;
}

Pixel Canvas::pixel(int x, int y) const {
  JP_CHECK(format_ == CanvasFormat::kPng, "Canvas::pixel on a vector canvas");
  JP_CHECK(x >= 0 && y >= 0 && x < width_ && y < height_, "pixel (", x, ", ", y, ") outside ",
           width_, "x", height_);
  cairo_surface_flush(surface_);
  const unsigned char* data = cairo_image_surface_get_data(surface_);
  const int stride = cairo_image_surface_get_stride(surface_);
  uint32_t argb = 0;
  std::copy_n(data + static_cast<size_t>(y) * stride + static_cast<size_t>(x) * 4, 4,
              reinterpret_cast<unsigned char*>(&argb));
  Pixel p;
  p.a = static_cast<uint8_t>(argb >> 24);
  const auto unpremultiply = [&](uint32_t c) {
    return p.a == 0 ? uint8_t{0} : static_cast<uint8_t>((c * 255 + p.a / 2) / p.a);
  };
  p.r = unpremultiply((argb >> 16) & 0xff);
  p.g = unpremultiply((argb >> 8) & 0xff);
  p.b = unpremultiply(argb & 0xff);
  return p;
}

Status Canvas::write_png(const std::filesystem::path& path) const {
  JP_CHECK(format_ == CanvasFormat::kPng, "Canvas::write_png on a vector canvas");
  auto bytes = encode_png(surface_);
  if (!bytes) return Error{path.string() + ": " + bytes.error()};
  return write_file_atomic(path, *bytes);
}

Status Canvas::finish() {
  JP_CHECK(!finished_, "Canvas::finish called twice");
  finished_ = true;
  if (cairo_status(cr_) != CAIRO_STATUS_SUCCESS) {
    return Error{(path_.empty() ? std::string("canvas") : path_.string()) +
                 ": drawing failed: " + cairo_status_to_string(cairo_status(cr_))};
  }
  if (format_ == CanvasFormat::kPng) {
    if (path_.empty()) {
      cairo_surface_flush(surface_);
      return Status::ok();
    }
    return write_png(path_);
  }
  cairo_surface_finish(surface_);
  if (cairo_surface_status(surface_) != CAIRO_STATUS_SUCCESS) {
    return Error{path_.string() + ": cannot write SVG: " +
                 cairo_status_to_string(cairo_surface_status(surface_))};
  }
  return write_file_atomic(path_, *svg_bytes_);
}

}  // namespace jp::render
