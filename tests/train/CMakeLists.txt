jp_add_test(checkpoint_test SOURCES checkpoint_test.cpp DEPS jp::train LABELS unit TORCH)
jp_add_test(checkpoint_golden_test SOURCES checkpoint_golden_test.cpp DEPS jp::train
            LABELS data TORCH)
jp_add_test(trainer_test SOURCES trainer_test.cpp DEPS jp::train jp::synth LABELS unit TORCH)
jp_add_test(overfit_test SOURCES overfit_test.cpp DEPS jp::train jp::synth LABELS unit slow TORCH)
jp_add_test(communicator_test SOURCES communicator_test.cpp DEPS jp::train LABELS unit TORCH)
