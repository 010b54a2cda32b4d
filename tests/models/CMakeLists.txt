jp_add_test(models_test SOURCES models_test.cpp DEPS jp::models jp::train LABELS unit TORCH)
jp_add_test(models_threads_test SOURCES threads_test.cpp DEPS jp::models LABELS unit TORCH)
jp_add_test(models_golden_test SOURCES models_golden_test.cpp DEPS jp::models jp::train
            LABELS data TORCH)
jp_add_test(joint_models_test SOURCES joint_models_test.cpp DEPS jp::models jp::train LABELS unit TORCH)
jp_add_test(actor_net_test SOURCES actor_net_test.cpp DEPS jp::models LABELS unit TORCH)
jp_add_test(sft_kernels_test SOURCES sft_kernels_test.cpp DEPS jp::models LABELS unit TORCH)
jp_add_test(sft_train_test SOURCES sft_train_test.cpp DEPS jp::models LABELS unit TORCH)
jp_add_test(packed_linear_test SOURCES packed_linear_test.cpp DEPS jp::models LABELS unit TORCH)
