// JP_CHECK: broken contracts throw (architecture.md §2.8), like TORCH_CHECK.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace jp {

// Thrown when a caller breaks a documented contract (not for bad data: that is Status/Expected).
class ContractError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace detail {
template <typename... Args>
[[noreturn]] void throw_check_failure(const char* condition, const char* file, int line,
                                      const Args&... args) {
  std::ostringstream out;
  out << "check failed: " << condition << " (" << file << ":" << line << ")";
  if constexpr (sizeof...(Args) > 0) {
    out << ": ";
    (out << ... << args);
  }
  throw ContractError(out.str());
}
}  // namespace detail

}  // namespace jp

#define JP_CHECK(condition, ...)                                                   \
  do {                                                                             \
    if (!(condition)) [[unlikely]] {                                               \
      ::jp::detail::throw_check_failure(#condition, __FILE__, __LINE__ __VA_OPT__(, ) \
                                            __VA_ARGS__);                          \
    }                                                                              \
  } while (0)
