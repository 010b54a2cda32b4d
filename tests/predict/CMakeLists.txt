jp_add_test(predict_test SOURCES predict_test.cpp
  DEPS jp::predict jp::train nlohmann_json::nlohmann_json LABELS data TORCH)
jp_add_test(session_test SOURCES session_test.cpp
  DEPS jp::predict jp::train jp::synth LABELS unit TORCH)
