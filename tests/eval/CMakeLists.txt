jp_add_test(eval_test SOURCES metrics_test.cpp consistency_test.cpp forecast_json_test.cpp timing_fit_test.cpp
  run_record_test.cpp DEPS jp::eval LABELS unit)
# Golden metric values (../shared/golden/metrics, computed with the av2 metric functions).
jp_add_test(eval_golden_test SOURCES metrics_golden_test.cpp
  DEPS jp::eval nlohmann_json::nlohmann_json LABELS data)
