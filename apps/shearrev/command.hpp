#pragma once
/// One subcommand of the `shearrev` program: `setup_x(app)` declares its options (into an
/// options struct it owns) and returns the subcommand plus the function that runs it.
/// Each run function returns the process exit code: 0 success, 1 bad input or failed job.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "core/status.hpp"

namespace shearrev::app {

struct Command {
  CLI::App* subcommand = nullptr;
  std::function<int()> run;
};

Command setup_info(CLI::App& app);
Command setup_convert(CLI::App& app);
Command setup_calibrate(CLI::App& app);
Command setup_reversal(CLI::App& app);
Command setup_synth(CLI::App& app);
Command setup_simulate(CLI::App& app);
Command setup_eta0(CLI::App& app);
Command setup_mastercurve(CLI::App& app);
Command setup_onset(CLI::App& app);
Command setup_report(CLI::App& app);
Command setup_compare(CLI::App& app);
Command setup_sweep(CLI::App& app);

/// Prints `shearrev: error: <message>` on stderr (one line) and returns exit code 1.
int report_error(const Error& error);
/// Prints `shearrev: warning: <message>` on stderr.
void report_warning(const std::string& message);

}  // namespace shearrev::app
