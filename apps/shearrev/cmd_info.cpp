// PLACEHOLDER: replaced by the real 'info' subcommand.
#include "apps/shearrev/command.hpp"

namespace shearrev::app {
Command setup_info(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("info", "(not built yet)");
  return {sub, [] { return report_error(make_error(ErrorCode::kUnsupported, "'info' is not built yet")); }};
}
}  // namespace shearrev::app
