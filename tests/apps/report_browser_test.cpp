// The generated report in a real browser (issue 5 §2): Debian's headless chromium loads the
// report, and the test fails on any console message (the report itself logs nothing unless a
// figure failed; chromium 156 prints every console message to stderr as
// `[...:INFO:CONSOLE:<line>] "<text>", source: <url> (<line>)` whatever its level, older
// versions as `CONSOLE(<line>)`), on a figure that did not decode (the report's load script
// writes the verdict into #figure-check, read back from the dumped DOM) and on an empty figure.
// It saves a screenshot PNG beside the test executable (build/<dir>/tests/
// report_browser_screenshot.png). Figure data are
// checked against the result files: the CSV beside each figure holds the numbers of rates.csv
// and eta_rev.csv.
//
// Skipped when chromium is not installed, unless SHEARREV_REQUIRE_BROWSER=1 (CI), then failed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "run_command.hpp"
#include "test_paths.hpp"

namespace shearrev::testing {
namespace {
namespace fs = std::filesystem;
using shearrev::testing::read_text_file;

/// chromium's path, or "" when it is not installed.
std::string find_chromium() {
  for (const char* name : {"chromium", "chromium-browser"}) {
    const char* path = std::getenv("PATH");
    std::stringstream dirs(path != nullptr ? path : "/usr/bin");
    std::string dir;
    while (std::getline(dirs, dir, ':')) {
      const fs::path candidate = fs::path(dir) / name;
      if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    }
  }
  return "";
}

#define SHEARREV_REQUIRE_BROWSER(path)                                 \
  do {                                                                 \
    if ((path).empty()) {                                              \
      const char* req = std::getenv("SHEARREV_REQUIRE_BROWSER");       \
      if (req != nullptr && std::string(req) == "1") {                 \
        FAIL() << "chromium is required (SHEARREV_REQUIRE_BROWSER=1)"; \
      }                                                                \
      GTEST_SKIP() << "chromium not installed";                        \
    }                                                                  \
  } while (false)

/// A CSV line split on commas outside double quotes (our figure CSVs quote names with commas).
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      if (quoted && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else {
        quoted = !quoted;
      }
    } else if (c == ',' && !quoted) {
      cells.emplace_back();
    } else if (c != '\r') {
      cells.back() += c;
    }
  }
  return cells;
}

/// A CSV file as header -> column of cells.
std::map<std::string, std::vector<std::string>> read_csv(const fs::path& p) {
  std::map<std::string, std::vector<std::string>> out;
  std::stringstream in(read_text_file(p));
  std::string line;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    auto cells = split_csv(line);
    if (header.empty()) {
      header = cells;
      continue;
    }
    for (std::size_t k = 0; k < header.size() && k < cells.size(); ++k) {
      out[header[k]].push_back(cells[k]);
    }
  }
  return out;
}

double to_double(const std::string& s) { return s.empty() ? NAN : std::stod(s); }

/// Two rates of synthetic data, read off by `shearrev reversal` into DIR/rev.
fs::path make_two_rate_reversal(const fs::path& dir) {
  const std::string profile = (source_dir() / "calibration/ares_g2_cone25mm_0.1rad.toml").string();
  std::vector<std::string> inputs;
  for (const char* rate : {"1", "4"}) {
    const fs::path file = dir / (std::string("silica_rate_") + rate + ".csv");
    auto r = run_shearrev({"synth", "reversal", "--profile", profile, "--out", file.string(),
                           "--truth", (dir / (std::string("truth_") + rate + ".json")).string(),
                           "--rate", rate, "--legs", "3", "--sample-rate", "2000", "--noise-V",
                           "0.002", "--seed", rate});
    if (r.exit_code != 0) throw std::runtime_error("synth failed: " + r.stderr_text);
    inputs.push_back(file.string());
  }
  std::vector<std::string> args = {"reversal"};
  args.insert(args.end(), inputs.begin(), inputs.end());
  args.insert(args.end(),
              {"--profile", profile, "--eta0", "0.98", "--out", (dir / "rev").string()});
  auto r = run_shearrev(args);
  if (r.exit_code != 0) throw std::runtime_error("reversal failed: " + r.stderr_text);
  return dir / "rev";
}

TEST(ReportInBrowser, LoadsWithoutConsoleErrorsAndEveryFigureDecodes) {
  const std::string chromium = find_chromium();
  SHEARREV_REQUIRE_BROWSER(chromium);
  const fs::path scratch = scratch_dir("report_browser");
  const fs::path rev = make_two_rate_reversal(scratch);
  const fs::path html = scratch / "report.html";
  auto r =
      run_shearrev({"report", rev.string(), (fixtures_dir() / "report" / "comparison").string(),
                    "--out", html.string(), "--title", "shearrev browser test"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;

  // The number of figures in the report, from the HTML itself.
  const std::string page = read_text_file(html);
  std::size_t figures = 0;
  for (std::size_t pos = 0; (pos = page.find("<img class=\"figure\"", pos)) != std::string::npos;
       ++pos) {
    ++figures;
  }
  // rates: components + overlay; per input: eta_rev + trace (x2); comparison: 2.
  EXPECT_EQ(figures, 8u);

  // Beside the test executable (the build tree's tests/), whatever the working directory.
  const fs::path screenshot =
      fs::read_symlink("/proc/self/exe").parent_path() / "report_browser_screenshot.png";
  fs::remove(screenshot);
  auto b = run({chromium, "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr",
                "--v=0", "--virtual-time-budget=5000", "--window-size=1200,3000",
                "--screenshot=" + screenshot.string(), "--dump-dom", "file://" + html.string()});
  ASSERT_EQ(b.exit_code, 0) << b.stderr_text;
  for (const auto& line : b.stderr_lines()) {
    EXPECT_EQ(line.find(":CONSOLE"), std::string::npos) << "console message: " << line;
    EXPECT_EQ(line.find("CONSOLE("), std::string::npos) << "console message: " << line;
  }
  const std::regex check(R"re(<div id="figure-check"[^>]*>)re");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(b.stdout_text, m, check)) << b.stdout_text.substr(0, 2000);
  const std::string div = m.str();
  EXPECT_NE(div.find("data-status=\"ok\""), std::string::npos) << div;
  EXPECT_NE(div.find("data-figures=\"" + std::to_string(figures) + "\""), std::string::npos) << div;
  const std::string shot = read_text_file(screenshot);
  ASSERT_GT(shot.size(), 8u) << "no screenshot at " << screenshot;
  EXPECT_EQ(shot.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));

  // No figure is empty: each CSV has drawn points, each SVG draws paths.
  const fs::path files = scratch / "report_files";
  std::size_t checked = 0;
  for (const auto& e : fs::directory_iterator(files)) {
    if (e.path().extension() != ".csv") continue;
    ++checked;
    auto csv = read_csv(e.path());
    std::size_t points = 0;
    for (std::size_t i = 0; i < csv["kind"].size(); ++i) {
      const std::string& kind = csv["kind"][i];
      if ((kind == "line" || kind == "points" || kind == "linepoints") &&
          std::isfinite(to_double(csv["y"][i]))) {
        ++points;
      }
    }
    EXPECT_GT(points, 0u) << e.path();
    fs::path svg = e.path();
    svg.replace_extension(".svg");
    const std::string text = read_text_file(svg);
    std::size_t paths = 0;
    for (std::size_t pos = 0; (pos = text.find("<path", pos)) != std::string::npos; ++pos) ++paths;
    EXPECT_GT(paths, 20u) << svg;
  }
  EXPECT_EQ(checked, figures);
}

TEST(ReportInBrowser, FigureDataEqualRatesCsvAndEtaRevCsv) {
  const fs::path scratch = scratch_dir("report_figure_data");
  const fs::path rev = make_two_rate_reversal(scratch);
  const fs::path html = scratch / "r.html";
  auto r = run_shearrev({"report", rev.string(), "--out", html.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  fs::path components, eta_rev;
  for (const auto& e : fs::directory_iterator(scratch / "r_files")) {
    const std::string name = e.path().filename().string();
    if (name.ends_with("-components.csv")) components = e.path();
    if (name.find("silica-rate-1") != std::string::npos && name.ends_with("-eta-rev.csv")) {
      eta_rev = e.path();
    }
  }
  ASSERT_FALSE(components.empty());
  ASSERT_FALSE(eta_rev.empty());

  // rates.csv -> the components figure: one point per input and component, same numbers.
  auto rates = read_csv(rev / "rates.csv");
  auto fig = read_csv(components);
  const std::map<std::string, std::string> names = {
      {"eta_inf", "η_∞ (steady)"}, {"eta_H", "η_H (hydrodynamic)"}, {"eta_C", "η_C (contact)"}};
  for (const auto& [column, series] : names) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < fig["series"].size(); ++i) {
      if (fig["series"][i] != series) continue;
      ASSERT_LT(k, rates[column].size());
      // Both files print the same double with 10 significant digits.
      EXPECT_EQ(to_double(fig["x"][i]), to_double(rates["shear_rate_1_per_s"][k]));
      EXPECT_EQ(to_double(fig["y"][i]), to_double(rates[column][k]));
      const double err = to_double(rates[column + "_stderr"][k]);
      // y_low = y - stderr, re-printed with 10 digits: equal to 1e-9 relative.
      EXPECT_NEAR(to_double(fig["y_low"][i]), to_double(rates[column][k]) - err,
                  1e-9 * std::abs(to_double(rates[column][k])));
      ++k;
    }
    EXPECT_EQ(k, rates[column].size()) << series;
  }

  // eta_rev.csv -> the eta_rev figure: every (strain, eta_rev) row, in order, per sign.
  auto curve = read_csv(rev / "silica_rate_1" / "eta_rev.csv");
  auto shown = read_csv(eta_rev);
  std::vector<std::pair<double, double>> expected, drawn;
  for (const char* sign : {"1", "-1"}) {
    for (std::size_t i = 0; i < curve["strain"].size(); ++i) {
      if (curve["rate_sign"][i] == sign) {
        expected.emplace_back(to_double(curve["strain"][i]), to_double(curve["eta_rev"][i]));
      }
    }
  }
  for (std::size_t i = 0; i < shown["kind"].size(); ++i) {
    if (shown["kind"][i] == "line") {
      drawn.emplace_back(to_double(shown["x"][i]), to_double(shown["y"][i]));
    }
  }
  ASSERT_EQ(drawn.size(), expected.size());
  for (std::size_t i = 0; i < drawn.size(); ++i) {
    EXPECT_EQ(drawn[i], expected[i]) << "row " << i;
  }
}

}  // namespace
}  // namespace shearrev::testing
