#include "jp/core/threads.h"

#include <dlfcn.h>

#include <atomic>
#include <filesystem>
#include <vector>

#include "jp/core/log.h"

namespace jp {

namespace {

template <typename Fn>
Fn lookup(void* handle, const char* name) {
  return reinterpret_cast<Fn>(dlsym(handle, name));
}

// dlopen handle of the library that provides `sgemm_`, or nullptr; fills the path.
void* sgemm_provider(std::string* path) {
  void* sgemm = dlsym(RTLD_DEFAULT, "sgemm_");
  if (sgemm == nullptr) return nullptr;
  Dl_info info{};
  if (dladdr(sgemm, &info) == 0 || info.dli_fname == nullptr) return nullptr;
  std::error_code ec;
  auto canonical = std::filesystem::canonical(info.dli_fname, ec);
  *path = ec ? std::string(info.dli_fname) : canonical.string();
  // RTLD_NOLOAD: only a handle to the already-loaded object (its refcount is bumped; we keep it).
  return dlopen(info.dli_fname, RTLD_LAZY | RTLD_NOLOAD);
}

}  // namespace

const char* to_string(BlasBackend backend) {
  switch (backend) {
    case BlasBackend::kNone: return "none";
    case BlasBackend::kOpenBlas: return "OpenBLAS";
    case BlasBackend::kMkl: return "MKL";
    case BlasBackend::kBlis: return "BLIS";
    case BlasBackend::kReference: return "reference BLAS";
    case BlasBackend::kUnknown: return "unknown BLAS";
  }
  return "?";
}

BlasInfo detect_blas() {
  BlasInfo info;
  void* handle = sgemm_provider(&info.library);
  if (info.library.empty()) return info;
  if (handle == nullptr) {
    info.backend = BlasBackend::kUnknown;
    return info;
  }
  using ConfigFn = char* (*)();
  if (auto config = lookup<ConfigFn>(handle, "openblas_get_config")) {
    info.backend = BlasBackend::kOpenBlas;
    if (const char* text = config()) info.config = text;
  } else if (lookup<void*>(handle, "mkl_get_max_threads") != nullptr ||
             lookup<void*>(handle, "MKL_Get_Max_Threads") != nullptr) {
    info.backend = BlasBackend::kMkl;
  } else if (lookup<void*>(handle, "bli_info_get_version_str") != nullptr) {
    info.backend = BlasBackend::kBlis;
  } else {
    const std::string name = std::filesystem::path(info.library).filename().string();
    info.backend = name.rfind("libblas.so", 0) == 0 ? BlasBackend::kReference
                                                     : BlasBackend::kUnknown;
  }
  return info;
}

bool set_blas_num_threads(int threads) {
  using SetFn = void (*)(int);
  std::vector<SetFn> setters;
  std::string path;
  if (void* handle = sgemm_provider(&path)) {
    if (auto fn = lookup<SetFn>(handle, "openblas_set_num_threads")) setters.push_back(fn);
  }
  // A separately loaded libopenblas (e.g. linked directly by libtorch) has its own pool.
  if (auto fn = lookup<SetFn>(RTLD_DEFAULT, "openblas_set_num_threads")) {
    if (setters.empty() || setters.front() != fn) setters.push_back(fn);
  }
  for (auto fn : setters) fn(threads < 1 ? 1 : threads);
  return !setters.empty();
}

bool warn_if_reference_blas() {
  const BlasInfo info = detect_blas();
  if (info.backend != BlasBackend::kReference) return false;
  static std::atomic<bool> warned{false};
  if (!warned.exchange(true)) {
    log::warn(
        "the generic reference BLAS ({}) serves matrix products: expect ~40x slower GEMMs. "
        "Install libopenblas0-pthread (it becomes the libblas.so.3 alternative).",
        info.library);
  }
  return true;
}

}  // namespace jp
