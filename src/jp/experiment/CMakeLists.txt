jp_add_library(experiment
  SOURCES experiment.cpp
  PUBLIC_DEPS jp::predict jp::train jp::eval
  PRIVATE_DEPS nlohmann_json::nlohmann_json
  TORCH)
