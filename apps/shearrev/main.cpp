// shearrev: command-line front end. Every subcommand lives in its own cmd_<name>.cpp.
#include <cstdio>
#include <exception>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "core/check.hpp"
#include "core/version.hpp"

namespace shearrev::app {
int report_error(const Error& error) {
  std::string line = error.message;
  for (char& c : line) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  std::fprintf(stderr, "shearrev: error: %s\n", line.c_str());
  return 1;
}
void report_warning(const std::string& message) {
  std::fprintf(stderr, "shearrev: warning: %s\n", message.c_str());
}
}  // namespace shearrev::app

int main(int argc, char** argv) {
  using namespace shearrev::app;
  CLI::App app{"shearrev: shear-reversal rheology analysis and critical-load-model simulation"};
  app.set_version_flag("--version", std::string("shearrev ") + shearrev::kVersion);
  app.require_subcommand(1);
  std::vector<Command> commands = {
      setup_info(app),  setup_convert(app),  setup_calibrate(app), setup_reversal(app),
      setup_synth(app), setup_simulate(app), setup_eta0(app),      setup_mastercurve(app),
      setup_onset(app), setup_report(app),   setup_compare(app),   setup_sweep(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 1 like any other bad input.
    return app.exit(e) == 0 ? 0 : 1;
  }
  try {
    for (auto& command : commands) {
      if (command.subcommand != nullptr && command.subcommand->parsed()) return command.run();
    }
  } catch (const shearrev::InternalError& e) {
    std::fprintf(stderr, "shearrev: %s (please report this bug)\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "shearrev: error: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shearrev: error: %s\n", e.what());
    return 1;
  }
  return 1;
}
