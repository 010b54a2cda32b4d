# Third-party dependencies, each wrapped once in an imported or interface target.
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

pkg_check_modules(SNAPPY REQUIRED IMPORTED_TARGET snappy)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)  # scene-cache checksums (XXH3)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of warm-start checkpoints
find_package(simdjson REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)  # configuration files (configs/*.yaml)

if(JP_WITH_RENDER)
  pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
endif()

if(JP_WITH_TORCH)
  # Debian's libtorch-dev by default; any other LibTorch (e.g. a CUDA build) via CMAKE_PREFIX_PATH.
  find_package(Torch REQUIRED)
  add_library(jp_torch INTERFACE)
  target_link_libraries(jp_torch INTERFACE ${TORCH_LIBRARIES})
  # TORCH_CXX_FLAGS carries the ABI define of the LibTorch build.
  separate_arguments(_jp_torch_flags UNIX_COMMAND "${TORCH_CXX_FLAGS}")
  target_compile_options(jp_torch INTERFACE ${_jp_torch_flags})

  # One precompiled <torch/torch.h> shared by every torch target (REUSE_FROM): a torch PCH
  # costs about a minute and a gigabyte per target, which dominated the CI build when each
  # test had its own. Libraries and executables all use the compiler's default code model
  # (no POSITION_INDEPENDENT_CODE, which would mix -fPIC and -fPIE), so the PCH stays valid
  # (-Winvalid-pch reports otherwise).
  add_library(jp_torch_pch OBJECT ${PROJECT_SOURCE_DIR}/cmake/torch_pch.cpp)
  target_link_libraries(jp_torch_pch PRIVATE jp_torch jp_warnings)
  target_precompile_headers(jp_torch_pch PRIVATE <torch/torch.h>)
endif()
