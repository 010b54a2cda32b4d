// BLAS thread control and detection for processes that link LibTorch (architecture.md §4). Torch-free:
// everything goes through the dynamic linker, so jp::core has no link-time BLAS dependency.
#pragma once

#include <string>

namespace jp {

enum class BlasBackend {
  kNone,       // no BLAS library is loaded in this process
  kOpenBlas,   // OpenBLAS (any threading variant)
  kMkl,        // Intel MKL
  kBlis,       // BLIS / AOCL-BLIS
  kReference,  // the generic Netlib reference libblas (~40x slower GEMM)
  kUnknown,    // some other library provides sgemm_
};

const char* to_string(BlasBackend backend);

struct BlasInfo {
  BlasBackend backend = BlasBackend::kNone;
  std::string library;  // canonical path of the library that provides sgemm_, empty for kNone
  std::string config;   // openblas_get_config() for OpenBLAS, else empty
};

// Which BLAS serves `sgemm_` in this process. Detection: dlsym(RTLD_DEFAULT, "sgemm_") resolves
// the symbol the way LibTorch's own calls do (global scope, load order); dladdr() names the
// providing library. That library (with its dependencies, via dlopen(RTLD_NOLOAD) + dlsym) is
// OpenBLAS if it exports openblas_get_config, MKL if mkl_get_max_threads, BLIS if
// bli_info_get_version_str; otherwise a provider named libblas.so* (Debian's
// /usr/lib/<arch>/blas/libblas.so.3 alternative) is the reference BLAS. Checking only whether
// libopenblas is mapped would be wrong: Debian's libtorch links libopenblas.so.0 *and*
// libblas.so.3, and sgemm_ comes from the latter.
BlasInfo detect_blas();

// Sets OpenBLAS's own thread pool (openblas_set_num_threads, looked up with dlsym; torch's
// at::set_num_threads does not reach it). Returns false when no OpenBLAS is loaded.
bool set_blas_num_threads(int threads);

// Logs one warning per process (jp::log::warn) when the reference BLAS is active. Returns true
// when the reference BLAS is active.
bool warn_if_reference_blas();

}  // namespace jp
