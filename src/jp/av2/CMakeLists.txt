jp_add_library(av2
  SOURCES types.cpp scenario.cpp scenario_writer.cpp static_map.cpp centerline.cpp dataset.cpp
  PUBLIC_DEPS jp::core jp::io
  PRIVATE_DEPS simdjson::simdjson)
