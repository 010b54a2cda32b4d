#include "jp/core/malloc_tuning.h"

#include <cstdlib>
#include <cstring>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "jp/core/log.h"

namespace jp {

bool malloc_tuning_wanted(const std::function<const char*(const char*)>& getenv) {
  if (const char* flag = getenv("JP_MALLOC_TUNING");
      flag != nullptr && std::strcmp(flag, "0") == 0) {
    return false;
  }
  for (const char* name : {"MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_",
                           "MALLOC_MMAP_MAX_"}) {
    if (getenv(name) != nullptr) return false;
  }
  const char* tunables = getenv("GLIBC_TUNABLES");
  return tunables == nullptr || std::strstr(tunables, "glibc.malloc.") == nullptr;
}

bool tune_malloc_for_tensors() {
  static bool applied = false;
  static std::once_flag once;
  std::call_once(once, [] {
#if defined(__GLIBC__)
    if (!malloc_tuning_wanted([](const char* name) { return std::getenv(name); })) {
      log::debug("malloc: the environment configures glibc malloc; left as it is");
      return;
    }
    // Either setting turns off glibc's adaptation of both thresholds.
    applied = mallopt(M_TRIM_THRESHOLD, static_cast<int>(kMallocTrimThreshold)) == 1 &&
              mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMallocMmapThreshold)) == 1;
    if (!applied) log::warn("malloc: mallopt refused the tensor settings; glibc defaults stay");
#endif
  });
  return applied;
}

}  // namespace jp
