jp_add_test(av2_scenario_test SOURCES scenario_test.cpp DEPS jp::av2 LABELS data)
jp_add_test(av2_dataset_test SOURCES dataset_test.cpp DEPS jp::av2 LABELS data)
jp_add_test(av2_centerline_test SOURCES centerline_test.cpp DEPS jp::av2 LABELS unit)
jp_add_test(av2_static_map_test SOURCES static_map_test.cpp DEPS jp::av2 nlohmann_json::nlohmann_json LABELS data)
