#include "jp/models/threads.h"

#include <ATen/Parallel.h>
#include <c10/util/Exception.h>

#include <mutex>

#include "jp/core/check.h"
#include "jp/core/log.h"
#include "jp/core/threads.h"

namespace jp::models {

void set_num_threads(int threads) {
  JP_CHECK(threads >= 1, "set_num_threads: threads must be >= 1, got ", threads);
  static std::once_flag interop_once;
  std::call_once(interop_once, [] {
    try {
      at::set_num_interop_threads(1);
    } catch (const c10::Error& error) {
      log::debug("inter-op threads already fixed: {}", error.what_without_backtrace());
    }
  });
  at::set_num_threads(threads);
  set_blas_num_threads(threads);
  warn_if_reference_blas();
}

}  // namespace jp::models
