jp_add_test(checkpoint_test SOURCES checkpoint_test.cpp DEPS jp::serialize jp::models LABELS unit TORCH)
# The reference checkpoint; one test also loads its optimizer state into an Adam (train/).
jp_add_test(checkpoint_golden_test SOURCES checkpoint_golden_test.cpp DEPS jp::serialize jp::train
            LABELS data TORCH)
