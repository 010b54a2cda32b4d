# The synthetic generator: determinism, AV2 semantics, physical plausibility over hundreds of
# scenarios, the interaction statistic, the data set writer and the round trip through our reader.
jp_add_test(synth_tests
  SOURCES
    geometry_test.cpp
    generator_test.cpp
    dataset_writer_test.cpp
    interaction_test.cpp
  DEPS jp::synth jp::av2)

# An independent reader (npm hyparquet under node, tests/io/read_with_hyparquet.mjs) reads a
# generated scenario; skips unless JP_HYPARQUET_DIR (default <build>/npm) holds hyparquet.
jp_add_test(synth_hyparquet_tests
  SOURCES hyparquet_synth_test.cpp
  DEPS jp::synth jp::av2 nlohmann_json::nlohmann_json)
target_compile_definitions(synth_hyparquet_tests PRIVATE
  JP_IO_TEST_DIR="${PROJECT_SOURCE_DIR}/tests/io"
  JP_HYPARQUET_DEFAULT_DIR="${PROJECT_BINARY_DIR}/npm")

# The `jointpred synth` and `jointpred demo` commands, run as a user would.
jp_add_test(synth_cli_tests SOURCES synth_cli_test.cpp DEPS jp::av2)
target_compile_definitions(synth_cli_tests PRIVATE JP_BINARY="$<TARGET_FILE:jointpred>")
add_dependencies(synth_cli_tests jointpred)
