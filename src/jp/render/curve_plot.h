// Training curves of one or several runs on shared axes: training and validation loss, the
// learning rate, and the validation metrics (minADE, minFDE, miss rate, brier-minFDE for K modes
// and for 1 mode) over epochs, one colour per run, the best epoch marked.
#pragma once

#include <filesystem>
#include <span>

#include "jp/core/status.h"
#include "jp/render/canvas.h"
#include "jp/render/run_history.h"

namespace jp::render {

struct CurvePlotOptions {
  int width = 1500;  // px
  int height = 900;  // px
};

// Draws onto `canvas`; `runs` must not be empty (a contract).
void draw_run_curves(Canvas& canvas, std::span<const RunHistory> runs);

// Draws to `path` (.png or .svg). Errors name the file and the cause.
Status render_run_curves(const std::filesystem::path& path, std::span<const RunHistory> runs,
                         const CurvePlotOptions& options = {});

}  // namespace jp::render
