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
  # at::parallel_for is a header template: it splits work over torch's OpenMP threads only in code
  # compiled with OpenMP (ATen/ParallelOpenMP.h tests _OPENMP); without it every parallel_for of
  # ours ran on the calling thread alone, whatever --threads said. LibTorch's CMake config does
  # not add the flag. Our code must use LibTorch's own OpenMP runtime, whose thread count
  # at::set_num_threads sets: Debian's LibTorch uses the system's libgomp; the wheel bundles its
  # own copy (torch/lib/libgomp.so.1), which we then link instead of the compiler's.
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  find_file(JP_TORCH_BUNDLED_GOMP libgomp.so.1 PATHS "${TORCH_INSTALL_PREFIX}/lib" NO_DEFAULT_PATH)
  if(JP_TORCH_BUNDLED_GOMP)
    separate_arguments(_jp_omp_flags UNIX_COMMAND "${OpenMP_CXX_FLAGS}")
    target_compile_options(jp_torch INTERFACE ${_jp_omp_flags})
    target_link_libraries(jp_torch INTERFACE "${JP_TORCH_BUNDLED_GOMP}")
    message(STATUS "OpenMP: LibTorch's bundled runtime ${JP_TORCH_BUNDLED_GOMP}")
  else()
    target_link_libraries(jp_torch INTERFACE OpenMP::OpenMP_CXX)
  endif()
  # The wheel's CUDA libraries (cuDNN, NCCL, cuBLAS, the CUDA runtime, ...) are separate PyPI
  # packages beside it, under site-packages/nvidia/*/lib, which libtorch_cuda finds through its
  # RPATH. A CUDA toolkit on the machine may hold older libraries of the same names (NCCL without
  # the symbols the wheel needs): the linker and the loader look in the wheel's folders first.
  file(GLOB _jp_wheel_cuda_libs LIST_DIRECTORIES true "${TORCH_INSTALL_PREFIX}/../nvidia/*/lib")
  foreach(_dir IN LISTS _jp_wheel_cuda_libs)
    get_filename_component(_dir "${_dir}" REALPATH)
    target_link_options(jp_torch INTERFACE "LINKER:-rpath-link,${_dir}" "LINKER:-rpath,${_dir}")
  endforeach()
  if(_jp_wheel_cuda_libs)
    list(LENGTH _jp_wheel_cuda_libs _jp_n)
    message(STATUS "LibTorch from a wheel: ${_jp_n} CUDA library folders of site-packages/nvidia go first")
  endif()

  # The LibTorch of the PyPI wheel (JP_TORCH=pip scripts/setup) ships its own {fmt} (v11 and
  # later) in its include folder, which would shadow the system's {fmt} that Debian's spdlog is
  # built against. A folder holding only a link to the system's fmt/ goes first (-I is searched
  # before LibTorch's -isystem folders); LibTorch's headers we use compile against either.
  get_target_property(_jp_torch_includes torch INTERFACE_INCLUDE_DIRECTORIES)
  foreach(_dir IN LISTS _jp_torch_includes)
    if(EXISTS "${_dir}/fmt/core.h")
      find_package(fmt REQUIRED)
      get_target_property(_jp_fmt_includes fmt::fmt INTERFACE_INCLUDE_DIRECTORIES)
      find_path(JP_SYSTEM_FMT_DIR fmt/core.h PATHS ${_jp_fmt_includes} NO_DEFAULT_PATH REQUIRED)
      set(_jp_fmt_shim "${CMAKE_BINARY_DIR}/system-fmt")
      file(MAKE_DIRECTORY "${_jp_fmt_shim}")
      file(CREATE_LINK "${JP_SYSTEM_FMT_DIR}/fmt" "${_jp_fmt_shim}/fmt" SYMBOLIC)
      target_include_directories(jp_torch BEFORE INTERFACE "$<BUILD_INTERFACE:${_jp_fmt_shim}>")
      message(STATUS "LibTorch bundles {fmt} in ${_dir}; the system's in ${JP_SYSTEM_FMT_DIR} goes first")
      break()
    endif()
  endforeach()

  # One precompiled <torch/torch.h> shared by every torch target (REUSE_FROM): a torch PCH
  # costs about a minute and a gigabyte per target, which dominated the CI build when each
  # test had its own. Libraries and executables all use the compiler's default code model
  # (no POSITION_INDEPENDENT_CODE, which would mix -fPIC and -fPIE), so the PCH stays valid
  # (-Winvalid-pch reports otherwise).
  add_library(jp_torch_pch OBJECT ${PROJECT_SOURCE_DIR}/cmake/torch_pch.cpp)
  target_link_libraries(jp_torch_pch PRIVATE jp_torch jp_warnings)
  target_precompile_headers(jp_torch_pch PRIVATE <torch/torch.h>)
endif()
