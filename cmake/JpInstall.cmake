# `cmake --install BUILD --prefix P`: the stage libraries (jointpred::core ... jointpred::predict),
# their headers under P/include/jointpred (included as "jp/<stage>/<file>.h"), the jointpred
# binary, and P/lib/cmake/jointpred/jointpredConfig.cmake, which finds the same dependencies the
# build used (LibTorch through find_dependency(Torch)). A project uses it with
#   find_package(jointpred REQUIRED)
#   target_link_libraries(app PRIVATE jointpred::predict)
# examples/predict_scenario/ is such a project; tests/install/ builds it against an install.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

get_property(_jp_targets GLOBAL PROPERTY JP_INSTALL_TARGETS)
set(_jp_interface_targets)
if(JP_WITH_TORCH)
  set_target_properties(jp_torch PROPERTIES EXPORT_NAME torch_interface)
  list(APPEND _jp_interface_targets jp_torch)
endif()
install(TARGETS ${_jp_targets} ${_jp_interface_targets}
        EXPORT jointpredTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/jointpred)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/jp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/jointpred
        FILES_MATCHING PATTERN "*.h")
install(TARGETS jointpred RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT jointpredTargets NAMESPACE jointpred::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/jointpred)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/jointpredConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/jointpredConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/jointpred)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/jointpredConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/jointpredConfig.cmake
              ${PROJECT_BINARY_DIR}/jointpredConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/jointpred)
