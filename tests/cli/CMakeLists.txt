jp_add_test(cli_test SOURCES cli_test.cpp DEPS nlohmann_json::nlohmann_json LABELS data)
target_compile_definitions(cli_test PRIVATE JP_BINARY="$<TARGET_FILE:jointpred>")
add_dependencies(cli_test jointpred)
