// PLACEHOLDER: replaced by the real 'reversal' subcommand.
#include "apps/shearrev/command.hpp"

namespace shearrev::app {
Command setup_reversal(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("reversal", "(not built yet)");
  return {sub, [] { return report_error(make_error(ErrorCode::kUnsupported, "'reversal' is not built yet")); }};
}
}  // namespace shearrev::app
