find_package(GTest REQUIRED)
include(GoogleTest)

add_library(jp_test_support STATIC support/shared_dir.cpp)
target_include_directories(jp_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(jp_test_support PRIVATE JP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(jp_test_support PUBLIC GTest::gtest jp_warnings)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(av2)
add_subdirectory(cli)
