// PNG encoding of Cairo image surfaces with zlib at a fast compression level: Cairo's own writer
// uses libpng's default level, which cost more than drawing a whole figure (BENCHMARKS.md,
// "Rendering"). Opaque images are written as RGB, others as RGBA (straight alpha).
#pragma once

#include <cairo.h>

#include <string>

#include "jp/core/status.h"

namespace jp::render {

// The PNG file bytes of an ARGB32 or RGB24 image surface; an error for other formats.
Expected<std::string> encode_png(cairo_surface_t* surface, int compression_level = 3);

}  // namespace jp::render
