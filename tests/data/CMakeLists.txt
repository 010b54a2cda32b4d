jp_add_test(data_test SOURCES data_test.cpp DEPS jp::data LABELS unit TORCH)
jp_add_test(data_golden_test SOURCES data_golden_test.cpp
  DEPS jp::data nlohmann_json::nlohmann_json LABELS data TORCH)
