// PLACEHOLDER: replaced by the real 'synth' subcommand.
#include "apps/shearrev/command.hpp"

namespace shearrev::app {
Command setup_synth(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("synth", "(not built yet)");
  return {sub, [] { return report_error(make_error(ErrorCode::kUnsupported, "'synth' is not built yet")); }};
}
}  // namespace shearrev::app
