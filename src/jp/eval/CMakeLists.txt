# Metrics and forecast files; no torch (architecture.md §1: eval builds and tests without it).
jp_add_library(eval
  SOURCES forecast.cpp metrics.cpp consistency.cpp forecast_json.cpp timing_fit.cpp run_record.cpp
  PUBLIC_DEPS jp::core jp::av2
  PRIVATE_DEPS jp::synth simdjson::simdjson nlohmann_json::nlohmann_json)
