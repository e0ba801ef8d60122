// PLACEHOLDER: replaced by the real 'simulate' subcommand.
#include "apps/shearrev/command.hpp"

namespace shearrev::app {
Command setup_simulate(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("simulate", "(not built yet)");
  return {sub, [] { return report_error(make_error(ErrorCode::kUnsupported, "'simulate' is not built yet")); }};
}
}  // namespace shearrev::app
