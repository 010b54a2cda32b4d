jp_add_test(joint_test SOURCES recombination_test.cpp DEPS jp::joint jp::eval LABELS unit)
