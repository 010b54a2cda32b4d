// Status and Expected<T>: the error tier for data-driven failures (architecture.md §2.8).
// A failure carries one human-readable line that names the file (or object) and the cause.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "jp/core/check.h"

namespace jp {

// Tag type so that `return Error{"..."}` converts to any Expected<T> (and to Status).
struct Error {
  std::string message;
};

// A success, or an error message. Messages are one line: "<what>: <cause>".
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : message_(std::move(error.message)) {}  // NOLINT: implicit
  static Status ok() { return Status(); }
  static Status error(std::string message) { return Status(std::move(message)); }

  bool is_ok() const { return !message_.has_value(); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const { return *this; }
  const std::string& message() const {
    JP_CHECK(message_.has_value(), "Status::message() on an ok status");
    return *message_;
  }
  // Prefixes the message with context, e.g. the file name: "file.parquet: <old message>".
  Status with_context(const std::string& context) && {
    if (message_) *message_ = context + ": " + *message_;
    return std::move(*this);
  }

 private:
  explicit Status(std::string message) : message_(std::move(message)) {}
  std::optional<std::string> message_;
};

// A value of type T or an error message.
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : state_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit
  Expected(Error error) : state_(std::in_place_index<1>, std::move(error.message)) {}  // NOLINT
  Expected(Status status) : state_(std::in_place_index<1>, status.message()) {}  // NOLINT

  bool has_value() const { return state_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & {
    JP_CHECK(has_value(), "Expected::value() on an error: ", std::get<1>(state_));
    return std::get<0>(state_);
  }
  const T& value() const& {
    JP_CHECK(has_value(), "Expected::value() on an error: ", std::get<1>(state_));
    return std::get<0>(state_);
  }
  T&& value() && {
    JP_CHECK(has_value(), "Expected::value() on an error: ", std::get<1>(state_));
    return std::get<0>(std::move(state_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const std::string& error() const {
    JP_CHECK(!has_value(), "Expected::error() on a value");
    return std::get<1>(state_);
  }
  Status status() const { return has_value() ? Status::ok() : Status::error(error()); }

  Expected with_context(const std::string& context) && {
    if (!has_value()) std::get<1>(state_) = context + ": " + std::get<1>(state_);
    return std::move(*this);
  }

 private:
  std::variant<T, std::string> state_;
};

}  // namespace jp

// Propagates an error Status/Expected from the current function.
#define JP_RETURN_IF_ERROR(expr)                                   \
  do {                                                             \
    auto _jp_status = (expr);                                      \
    if (!_jp_status) return ::jp::Error{_jp_status.status().message()}; \
  } while (0)

#define JP_CONCAT_INNER(a, b) a##b
#define JP_CONCAT(a, b) JP_CONCAT_INNER(a, b)
// JP_ASSIGN_OR_RETURN(auto x, expr): binds the value of an Expected or returns its error.
#define JP_ASSIGN_OR_RETURN(lhs, expr) \
  JP_ASSIGN_OR_RETURN_IMPL(JP_CONCAT(_jp_expected_, __LINE__), lhs, expr)
#define JP_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                             \
  if (!tmp) return ::jp::Error{tmp.error()};     \
  lhs = std::move(tmp).value()
