# Figures with Cairo: scenes with predicted worlds, training curves (architecture.md §1). No torch.
jp_add_library(render
  SOURCES canvas.cpp color.cpp view_transform.cpp scene_painter.cpp scene_figure.cpp
          run_history.cpp curve_plot.cpp png_encoder.cpp
  PUBLIC_DEPS jp::core jp::av2 jp::eval PkgConfig::CAIRO
  PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB)
