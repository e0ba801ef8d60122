// shearrev report RESULT_DIR... --out report.html [--title TEXT]
// One self-contained HTML report of shearrev result directories (reversal top directory or
// per-input directory, mastercurve, eta0, onset, simulate, sweep, compare): figures inline, a table
// of each result's numbers with uncertainties, its warnings and its provenance
// (lib/report/report.hpp). Every figure is also written as SVG, PNG and the CSV of its data into
// OUT_files/ beside the report. Every directory is loaded and checked before anything is drawn;
// on any error nothing is written and the one-line error names the directory and the file.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "report/report.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct ReportCommandOptions {
  std::vector<std::string> dirs;
  std::string out;
  std::string title = "shearrev report";
  int width_px = 900;
  int height_px = 600;
};

int run_report(const ReportCommandOptions& o) {
  std::vector<fs::path> dirs(o.dirs.begin(), o.dirs.end());
  report::ReportOptions options{
      .title = o.title, .figure_width_px = o.width_px, .figure_height_px = o.height_px};
  auto written = report::write_report(dirs, o.out, options);
  if (!written) return report_error(written.error());
  for (const auto& note : written->notes) fmt::print("note: {}\n", note);
  fmt::print("wrote {} ({} section(s), {} figure(s); figure files in {})\n", written->html.string(),
             written->sections, written->figures, written->files_dir.string());
  return 0;
}

}  // namespace

Command setup_report(CLI::App& app) {
  auto options = std::make_shared<ReportCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "report",
      "Write one self-contained HTML report (figures inline, no network) of result directories: "
      "reversal, mastercurve, eta0, onset, simulate, sweep, compare. Figures also go to "
      "OUT_files/ as "
      "SVG, PNG and CSV.");
  sub->add_option("dirs", options->dirs, "Result directories written by shearrev commands")
      ->required();
  sub->add_option("--out", options->out, "Report file to write (NAME.html)")->required();
  sub->add_option("--title", options->title, "Title of the report")->capture_default_str();
  sub->add_option("--width", options->width_px, "Figure width [px], 200..4000")
      ->capture_default_str();
  sub->add_option("--height", options->height_px, "Figure height [px], 150..4000")
      ->capture_default_str();
  return {sub, [options] { return run_report(*options); }};
}

}  // namespace shearrev::app
