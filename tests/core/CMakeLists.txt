jp_add_test(core_test SOURCES core_test.cpp DEPS jp::core LABELS unit)
jp_add_test(malloc_tuning_test SOURCES malloc_tuning_test.cpp DEPS jp::core LABELS unit)
jp_add_test(dir_lock_test SOURCES dir_lock_test.cpp DEPS jp::core LABELS unit)
jp_add_test(layering_test SOURCES layering_test.cpp LABELS unit)
