#pragma once
/// Errors that a user's file, option or data can cause, and a small Expected<T>.
///
/// C++20 has no std::expected, so shearrev carries its own. Library code never prints and never
/// exits: every failure that an input can cause comes back as an Error whose message is one line
/// naming *what* failed, *where* (file, line, byte offset, channel, sample) and what was
/// expected. Apps print `Error::message` and map it to exit code 1. Our own bugs are caught by
/// SHEARREV_CHECK (check.hpp), not by Error.
#include <fmt/format.h>

#include <string>
#include <utility>
#include <variant>

namespace shearrev {

enum class ErrorCode {
  kInvalidArgument,  ///< an option or a profile value breaks its rule
  kNotFound,         ///< a file, channel, key or reversal that is not there
  kParse,            ///< text that does not follow its format
  kCorrupt,          ///< binary data whose lengths or offsets do not fit the file
  kIo,               ///< the operating system refused a read or a write
  kUnsupported,      ///< a valid input this version cannot handle
  kNumerical,        ///< a computation that cannot go on (singular matrix, step collapse)
  kCancelled,        ///< stopped on request (a signal) after saving what lets it continue
};

/// One-line description of a failure. `message` is complete on its own (it already contains
/// the file and the place), so callers can print it as is.
struct Error {
  ErrorCode code = ErrorCode::kInvalidArgument;
  std::string message;

  /// Prefix the message with more context ("while reading calibration: ...").
  [[nodiscard]] Error with_context(const std::string& context) const {
    return Error{code, context + ": " + message};
  }
};

/// Builds an Error whose message is `<where>: <what>`; `where` is usually `file:line` or
/// `file: byte 1234`.
template <typename... Args>
[[nodiscard]] Error make_error(ErrorCode code, fmt::format_string<Args...> format, Args&&... args) {
  return Error{code, fmt::format(format, std::forward<Args>(args)...)};
}

/// Either a value or an Error. Deliberately small: value(), error(), has_value(), operator bool,
/// operator* and operator->.
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : storage_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Expected(Error error) : storage_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  [[nodiscard]] bool has_value() const { return storage_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & { return std::get<0>(storage_); }
  const T& value() const& { return std::get<0>(storage_); }
  T&& value() && { return std::get<0>(std::move(storage_)); }
  const Error& error() const { return std::get<1>(storage_); }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Error> storage_;
};

/// Success, or an Error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error)
      : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)
  static Status ok() { return Status(); }

  [[nodiscard]] bool is_ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

}  // namespace shearrev

/// Returns the error of an Expected/Status expression from the enclosing function.
#define SHEARREV_RETURN_IF_ERROR(expr)                      \
  do {                                                      \
    auto&& shearrev_status_ = (expr);                       \
    if (!shearrev_status_) return shearrev_status_.error(); \
  } while (false)

// The arguments below are a token to paste, a declaration (`auto x`) and a variable name:
// parenthesising them, as bugprone-macro-parentheses asks, would not compile.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define SHEARREV_CONCAT_INNER_(a, b) a##b
#define SHEARREV_CONCAT_(a, b) SHEARREV_CONCAT_INNER_(a, b)
/// `SHEARREV_ASSIGN_OR_RETURN(auto x, f());` unwraps an Expected or returns its error.
#define SHEARREV_ASSIGN_OR_RETURN(lhs, expr) \
  SHEARREV_ASSIGN_OR_RETURN_IMPL_(SHEARREV_CONCAT_(shearrev_expected_, __LINE__), lhs, expr)
#define SHEARREV_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                    \
  if (!tmp) return tmp.error();                         \
  lhs = std::move(tmp).value()
// NOLINTEND(bugprone-macro-parentheses)
