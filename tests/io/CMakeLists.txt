add_library(jp_io_test_builder STATIC parquet_test_builder.cpp)
target_include_directories(jp_io_test_builder PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jp_io_test_builder PUBLIC jp::io PRIVATE jp_warnings)

jp_add_test(io_unit_tests
  SOURCES
    thrift_compact_test.cpp
    rle_hybrid_test.cpp
    compression_test.cpp
    parquet_reader_test.cpp
    parquet_writer_test.cpp
    csv_format_test.cpp
  DEPS jp::io jp_io_test_builder ZLIB::ZLIB)

# Real files under ../shared (JP_SHARED_DIR): golden cells and page headers, damaged copies.
jp_add_test(io_data_tests
  SOURCES parquet_golden_test.cpp parquet_robustness_test.cpp
  DEPS jp::io nlohmann_json::nlohmann_json
  LABELS data)

# An independent reader (npm hyparquet under node) reads our writer's files; skips unless
# JP_HYPARQUET_DIR (default <build>/npm, where scripts/setup installs it) holds hyparquet.
jp_add_test(io_hyparquet_tests
  SOURCES hyparquet_test.cpp
  DEPS jp::io nlohmann_json::nlohmann_json)
target_compile_definitions(io_hyparquet_tests PRIVATE JP_IO_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  JP_HYPARQUET_DEFAULT_DIR="${PROJECT_BINARY_DIR}/npm")
