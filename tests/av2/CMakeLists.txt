jp_add_test(av2_scenario_test SOURCES scenario_test.cpp DEPS jp::av2 LABELS data)
jp_add_test(av2_dataset_test SOURCES dataset_test.cpp DEPS jp::av2 LABELS data)
jp_add_test(av2_centerline_test SOURCES centerline_test.cpp DEPS jp::av2 LABELS unit)
jp_add_test(av2_static_map_test SOURCES static_map_test.cpp DEPS jp::av2 nlohmann_json::nlohmann_json LABELS data)
# Submission files read back by our reader and by hyparquet (skips without node/hyparquet, like
# tests/io/hyparquet_test.cpp; JP_HYPARQUET_DIR overrides <build>/npm).
jp_add_test(av2_submission_test SOURCES submission_test.cpp DEPS jp::av2 nlohmann_json::nlohmann_json)
target_compile_definitions(av2_submission_test PRIVATE
  JP_HYPARQUET_SCRIPT="${PROJECT_SOURCE_DIR}/tests/io/read_with_hyparquet.mjs"
  JP_HYPARQUET_DEFAULT_DIR="${PROJECT_BINARY_DIR}/npm")
