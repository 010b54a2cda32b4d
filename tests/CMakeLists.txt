find_package(GTest REQUIRED)
include(GoogleTest)

add_library(jp_test_support STATIC support/shared_dir.cpp support/run_binary.cpp)
target_include_directories(jp_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(jp_test_support PRIVATE JP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(jp_test_support PUBLIC GTest::gtest jp_warnings)
if(JP_WITH_TORCH)
  # Every torch test process starts from one seed of LibTorch's global generator.
  add_library(jp_test_torch_seed OBJECT support/torch_seed.cpp)
  target_link_libraries(jp_test_torch_seed PRIVATE jp_torch jp_warnings)
  target_precompile_headers(jp_test_torch_seed REUSE_FROM jp_torch_pch)
endif()

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(av2)
add_subdirectory(synth)
add_subdirectory(scene)
add_subdirectory(eval)
add_subdirectory(joint)
if(JP_WITH_RENDER)
  add_subdirectory(render)
endif()
if(JP_WITH_TORCH)
  add_subdirectory(data)
  add_subdirectory(models)
  add_subdirectory(serialize)
  add_subdirectory(losses)
  add_subdirectory(train)
  add_subdirectory(predict)
endif()
add_subdirectory(cli)
add_subdirectory(peers)
if(JP_WITH_TORCH)
  # cmake --install, then examples/predict_scenario built against the install with
  # find_package(jointpred), predicting like the CLI.
  add_test(NAME Install.ExampleProjectPredictsLikeTheCli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/install-test)
  set_tests_properties(Install.ExampleProjectPredictsLikeTheCli PROPERTIES LABELS "unit"
                       TIMEOUT 600)
endif()
if(JP_WITH_TORCH)
  # The prepared GPU check's dry run (every step on the CPU, few steps): keeps scripts/gpu-check
  # working between the sessions that have a GPU. Skips (77) without the reference data.
  add_test(NAME GpuCheck.DryRun
           COMMAND ${CMAKE_COMMAND} -E env JP_BUILD_DIR=${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/scripts/gpu-check --dry-run
                   ${CMAKE_CURRENT_BINARY_DIR}/gpu-check-dry-run)
  set_tests_properties(GpuCheck.DryRun PROPERTIES SKIP_RETURN_CODE 77 LABELS "long" TIMEOUT 600
                       RUN_SERIAL TRUE)
endif()
