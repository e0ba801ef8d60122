#include "core/check.hpp"

#include <fmt/format.h>

namespace shearrev {
void internal_check_failed(const char* condition, const char* file, int line,
                           const std::string& message) {
  throw InternalError(fmt::format("internal error at {}:{}: check '{}' failed: {}", file, line,
                                  condition, message));
}
}  // namespace shearrev
