# jp_warnings: the project's warning flags, linked PRIVATE into every target.
add_library(jp_warnings INTERFACE)
target_compile_options(jp_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wno-unused-parameter -Winvalid-pch>)
if(JP_WERROR)
  target_compile_options(jp_warnings INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

# jp_add_library(<stage> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...] [TORCH])
# One library per pipeline stage: target jp_<stage>, alias jp::<stage>, sources under src/jp/<stage>.
# TORCH links LibTorch publicly and gives the target the shared precompiled torch header.
# Every stage is installed and exported as jointpred::<stage> (cmake/JpInstall.cmake).
function(jp_add_library stage)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target jp_${stage})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(jp::${stage} ALIAS ${target})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                              $<INSTALL_INTERFACE:include/jointpred>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS}
                                                              $<BUILD_INTERFACE:jp_warnings>)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${stage})
  set_property(GLOBAL APPEND PROPERTY JP_INSTALL_TARGETS ${target})
  if(ARG_TORCH)
    target_link_libraries(${target} PUBLIC jp_torch)
    target_precompile_headers(${target} REUSE_FROM jp_torch_pch)
  endif()
endfunction()

# jp_add_test(<name> SOURCES ... DEPS ... [LABELS ...] [TORCH])
# One GoogleTest executable, its tests discovered by CTest. JP_SHARED_DIR is passed through
# the environment (default <repo>/../shared) so real-data tests can find the shared folder.
function(jp_add_test name)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} jp_test_support GTest::gtest_main jp_warnings)
  if(ARG_TORCH)
    target_precompile_headers(${name} REUSE_FROM jp_torch_pch)
    target_link_libraries(${name} PRIVATE jp_test_torch_seed)  # tests/support/torch_seed.cpp
  endif()
  set(labels unit)
  if(ARG_LABELS)
    set(labels ${ARG_LABELS})
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES LABELS "${labels}"
    DISCOVERY_TIMEOUT 60)
endfunction()
