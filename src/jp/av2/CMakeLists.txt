jp_add_library(av2
  SOURCES types.cpp scenario.cpp scenario_writer.cpp static_map.cpp static_map_writer.cpp
          centerline.cpp dataset.cpp scenario_source.cpp scenario_summary.cpp submission.cpp
  PUBLIC_DEPS jp::core jp::io
  PRIVATE_DEPS simdjson::simdjson nlohmann_json::nlohmann_json)
