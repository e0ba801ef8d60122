#pragma once
/// Always-on internal consistency checks: for our own bugs, never for user input (use Error).
/// A failed check throws shearrev::InternalError; apps catch it, print it and exit with code 2.
#include <stdexcept>
#include <string>

namespace shearrev {
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};
[[noreturn]] void internal_check_failed(const char* condition, const char* file, int line,
                                        const std::string& message);
}  // namespace shearrev

#define SHEARREV_CHECK(cond, msg)                                                     \
  do {                                                                                \
    if (!(cond)) ::shearrev::internal_check_failed(#cond, __FILE__, __LINE__, (msg)); \
  } while (false)
