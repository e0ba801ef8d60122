// PLACEHOLDER: replaced by the real 'convert' subcommand.
#include "apps/shearrev/command.hpp"

namespace shearrev::app {
Command setup_convert(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("convert", "(not built yet)");
  return {sub, [] { return report_error(make_error(ErrorCode::kUnsupported, "'convert' is not built yet")); }};
}
}  // namespace shearrev::app
