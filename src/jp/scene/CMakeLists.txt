jp_add_library(scene
  SOURCES scene_options.cpp reference_numerics.cpp actor_selection.cpp lane_tokens.cpp rpe.cpp
          simpl_scene.cpp
  PUBLIC_DEPS jp::core jp::av2)
# Bit-exact reproduction of the reference rounding (reference_numerics.h): no contraction of
# a * b + c into FMAs; no errno on sqrt, so that the RPE loop vectorises.
target_compile_options(jp_scene PRIVATE -ffp-contract=off -fno-math-errno)
