jp_add_test(render_test SOURCES render_test.cpp run_history_test.cpp svg_check.cpp test_scenes.cpp
  DEPS jp::render jp::synth LABELS unit)
# Real AV2 scenes from ../shared/data/av2 (skips when absent).
jp_add_test(render_data_test SOURCES render_data_test.cpp svg_check.cpp test_scenes.cpp
  DEPS jp::render jp::synth LABELS data)
# The render and plot-run subcommands as a user runs them.
jp_add_test(render_cli_test SOURCES render_cli_test.cpp test_scenes.cpp DEPS jp::render jp::synth LABELS unit)
target_compile_definitions(render_cli_test PRIVATE JP_BINARY="$<TARGET_FILE:jointpred>")
add_dependencies(render_cli_test jointpred)
