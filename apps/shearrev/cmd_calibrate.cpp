// PLACEHOLDER: replaced by the real 'calibrate' subcommand.
#include "apps/shearrev/command.hpp"

namespace shearrev::app {
Command setup_calibrate(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("calibrate", "(not built yet)");
  return {sub, [] { return report_error(make_error(ErrorCode::kUnsupported, "'calibrate' is not built yet")); }};
}
}  // namespace shearrev::app
