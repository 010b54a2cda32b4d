jp_add_test(scene_test SOURCES simpl_scene_test.cpp DEPS jp::scene LABELS unit)
# The test evaluates the reference numerics inline (reference_numerics.h): no FMA contraction.
target_compile_options(scene_test PRIVATE -ffp-contract=off)
if(JP_WITH_TORCH)
  # Golden comparisons read the reference's .pt files with torch::pickle_load.
  jp_add_test(scene_golden_test SOURCES simpl_scene_golden_test.cpp
    DEPS jp::scene jp_torch nlohmann_json::nlohmann_json LABELS data TORCH)
endif()
