// End-to-end tests of `shearrev report` (and of the `masked` channel `shearrev reversal` writes
// into calibrated.h5 for the report's trace figure).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "io/readers.hpp"
#include "run_command.hpp"
#include "test_paths.hpp"

namespace shearrev::testing {
namespace {
namespace fs = std::filesystem;
using shearrev::testing::read_text_file;

fs::path report_fixture(const std::string& name) { return fixtures_dir() / "report" / name; }

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

// The example run of the README: one input, with calibrated.h5.
const fs::path& example_reversal() {
  static const fs::path dir = [] {
    fs::path d = scratch_dir("report_cli_example");
    auto r = run_shearrev(
        {"reversal", (source_dir() / "data/example/silica_reversal_2per_s.csv").string(),
         "--profile", (source_dir() / "calibration/ares_g2_cone25mm_0.1rad.toml").string(),
         "--eta0", "0.98", "--out", (d / "rev").string()});
    if (r.exit_code != 0) throw std::runtime_error("shearrev reversal failed: " + r.stderr_text);
    return d / "rev";
  }();
  return dir;
}

void expect_one_error_line_and_no_report(const RunResult& r, const fs::path& out,
                                         const std::string& expected) {
  EXPECT_EQ(r.exit_code, 1) << r.stderr_text;
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1u) << r.stderr_text;
  EXPECT_EQ(lines[0].rfind("shearrev: error: ", 0), 0u) << lines[0];
  EXPECT_NE(lines[0].find(expected), std::string::npos) << lines[0];
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.parent_path() / (out.stem().string() + "_files")));
  for (const auto& e : fs::directory_iterator(out.parent_path())) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
}

TEST(ReversalOutput, CalibratedH5HoldsTheMaskedSamplesAsAChannel) {
  const fs::path dir = example_reversal() / "silica_reversal_2per_s";
  auto d = io::read_hdf5(dir / "calibrated.h5");
  ASSERT_TRUE(d) << d.error().message;
  const Channel* masked = d->blocks.at(0).find_channel("masked");
  ASSERT_NE(masked, nullptr);
  // The compact calibrated.h5 gives the time as the channels' uniform time base.
  const Channel* stress = d->blocks.at(0).find_channel("stress_Pa");
  ASSERT_NE(stress, nullptr);
  ASSERT_TRUE(masked->time_base.has_value());
  EXPECT_EQ(masked->samples.size(), stress->samples.size());
  std::size_t count = 0;
  for (double v : masked->samples) {
    EXPECT_TRUE(v == 0.0 || v == 1.0);
    count += v != 0.0;
  }
  const auto summary = nlohmann::json::parse(read_text_file(dir / "summary.json"));
  // The summary counts the legs after reversals; the channel also flags the start-up leg.
  const auto after_reversals = summary["diagnostics"]["masked_samples"].get<std::size_t>();
  EXPECT_GT(after_reversals, 0u);
  EXPECT_GE(count, after_reversals);
}

TEST(ReportCli, WritesAReportOfReversalAndComparisonDirectories) {
  const fs::path out = scratch_dir("report_cli_ok") / "report.html";
  auto r = run_shearrev({"report", example_reversal().string(),
                         report_fixture("comparison").string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_TRUE(r.stderr_text.empty()) << r.stderr_text;
  const std::string html = read_text_file(out);
  EXPECT_NE(html.find("Reversal read-off: silica_reversal_2per_s"), std::string::npos);
  EXPECT_NE(html.find("Simulation against experiment"), std::string::npos);
  EXPECT_NE(html.find("faeb821b258cb73750e564042a535233689b9029cd47bccd1b46f30d357e59f9"),
            std::string::npos)
      << "the input's SHA-256 is in the provenance";
  // The trace figure shows the masked samples: its CSV has a "masked samples" series.
  bool masked_points = false;
  for (const auto& e : fs::directory_iterator(out.parent_path() / "report_files")) {
    if (e.path().filename().string().find("-trace.csv") == std::string::npos) continue;
    masked_points = read_text_file(e.path()).find(",points,masked samples,") != std::string::npos;
  }
  EXPECT_TRUE(masked_points);
}

TEST(ReportCli, RejectsADirectoryThatIsNotAResult) {
  const fs::path scratch = scratch_dir("report_cli_not_result");
  fs::create_directories(scratch / "empty");
  const fs::path out = scratch / "out" / "report.html";
  fs::create_directories(out.parent_path());
  auto r = run_shearrev({"report", report_fixture("comparison").string(),
                         (scratch / "empty").string(), "--out", out.string()});
  expect_one_error_line_and_no_report(r, out,
                                      "no summary.json, comparison.json, sweep.json or rates.csv");
}

TEST(ReportCli, RejectsAnOlderSchemaNamingIt) {
  const fs::path scratch = scratch_dir("report_cli_old");
  write_text(scratch / "old" / "summary.json", R"({"schema": "shearrev.onset.v0"})");
  const fs::path out = scratch / "out" / "report.html";
  fs::create_directories(out.parent_path());
  auto r = run_shearrev({"report", (scratch / "old").string(), "--out", out.string()});
  expect_one_error_line_and_no_report(r, out, "'shearrev.onset.v0'");
}

TEST(ReportCli, NamesTheMissingFileOfAnIncompleteResult) {
  const fs::path scratch = scratch_dir("report_cli_missing");
  fs::create_directories(scratch / "rev");
  fs::copy_file(report_fixture("reversal") / "silica_reversal_2per_s" / "summary.json",
                scratch / "rev" / "summary.json");
  const fs::path out = scratch / "out" / "report.html";
  fs::create_directories(out.parent_path());
  auto r = run_shearrev({"report", (scratch / "rev").string(), "--out", out.string()});
  expect_one_error_line_and_no_report(r, out, "eta_rev.csv is missing");
}

TEST(ReportCli, SaysTheOutputDirectoryDoesNotExistAndWritesNothing) {
  const fs::path scratch = scratch_dir("report_cli_no_out_dir");
  const fs::path out = scratch / "missing" / "x.html";
  auto r = run_shearrev({"report", report_fixture("comparison").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1) << r.stderr_text;
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1u) << r.stderr_text;
  EXPECT_NE(lines[0].find("directory '" + (scratch / "missing").string() + "' does not exist"),
            std::string::npos)
      << lines[0];
  EXPECT_EQ(lines[0].find("is not a directory"), std::string::npos) << lines[0];
  EXPECT_FALSE(fs::exists(scratch / "missing"));  // not created either
  EXPECT_TRUE(fs::is_empty(scratch));
}

TEST(ReportCli, SaysTheOutputParentIsNotADirectoryWhenItIsAFile) {
  const fs::path scratch = scratch_dir("report_cli_out_parent_file");
  write_text(scratch / "file", "not a directory");
  const fs::path out = scratch / "file" / "x.html";
  auto r = run_shearrev({"report", report_fixture("comparison").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1) << r.stderr_text;
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1u) << r.stderr_text;
  EXPECT_NE(lines[0].find("is not a directory"), std::string::npos) << lines[0];
  EXPECT_EQ(read_text_file(scratch / "file"), "not a directory");
}

TEST(ReportCli, LeavesAnExistingReportUntouchedOnError) {
  const fs::path scratch = scratch_dir("report_cli_keep");
  const fs::path out = scratch / "report.html";
  write_text(out, "previous report");
  fs::create_directories(scratch / "empty");
  auto r = run_shearrev({"report", (scratch / "empty").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(read_text_file(out), "previous report");
}

}  // namespace
}  // namespace shearrev::testing
