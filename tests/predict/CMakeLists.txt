jp_add_test(predict_test SOURCES predict_test.cpp
  DEPS jp::predict nlohmann_json::nlohmann_json LABELS data TORCH)
jp_add_test(session_test SOURCES session_test.cpp
  DEPS jp::predict jp::synth LABELS unit TORCH)
