jp_add_test(optimizer_state_test SOURCES optimizer_state_test.cpp DEPS jp::train LABELS unit TORCH)
jp_add_test(warm_start_test SOURCES warm_start_test.cpp DEPS jp::train LABELS unit TORCH)
jp_add_test(trainer_test SOURCES trainer_test.cpp DEPS jp::train jp::synth LABELS unit TORCH)
jp_add_test(overfit_test SOURCES overfit_test.cpp DEPS jp::train jp::synth LABELS unit slow TORCH)
jp_add_test(communicator_test SOURCES communicator_test.cpp DEPS jp::train LABELS unit TORCH)
jp_add_test(adam_step_test SOURCES adam_step_test.cpp DEPS jp::train LABELS unit TORCH)
jp_add_test(trainer_parts_test SOURCES epoch_sums_test.cpp step_plan_test.cpp DEPS jp::train
            LABELS unit TORCH)
# The trainer against the reference's gradients and learning curve (golden/training/).
jp_add_test(training_golden_test SOURCES training_golden_test.cpp DEPS jp::train
            nlohmann_json::nlohmann_json LABELS data TORCH)
target_compile_definitions(training_golden_test PRIVATE JP_BINARY="$<TARGET_FILE:jointpred>")
add_dependencies(training_golden_test jointpred)
