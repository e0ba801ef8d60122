// `shearrev report` on REAL command output: small synthetic inputs go through `shearrev eta0`,
// `shearrev mastercurve`, `shearrev onset` and `shearrev synth reversal` + `shearrev reversal`,
// then `shearrev report` shows all four result directories. Every figure's CSV
// (OUT_files/*.csv: panel,kind,series,x,x_high,y,y_low,y_high) must hold exactly the numbers of
// the result files it draws: eta0.csv and model_curve.csv, shifts.csv and shift_law_curve.csv,
// master_curve.csv, fit_curve.csv/model_curve.csv/onset.csv, rates.csv and eta_rev.csv.
//
// The inputs are written here from closed-form truth (as in flow_cli_test.cpp, but fewer
// points: the point is the report's faithfulness, not the fits). Figure CSVs carry 10
// significant digits, so "exactly" means a relative difference below 1e-9 (the rounding of the
// 10th digit is at most 5e-10 relative).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "maxwell_spectrum.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using shearrev::testing::read_text_file;
using testing::run_shearrev;

constexpr double kC2K = 273.15;
constexpr double kStressPerTorque = 2.445e5;  // 25 mm cone [Pa per N m]

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

/// A CSV table with RFC 4180 quoting (figure series names may hold commas); '#' comment lines
/// before the header are skipped.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  [[nodiscard]] std::size_t column(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) {
      ADD_FAILURE() << "no column " << name;
      return 0;
    }
    return static_cast<std::size_t>(it - header.begin());
  }
  [[nodiscard]] std::vector<std::string> text(const std::string& name) const {
    std::vector<std::string> out;
    const std::size_t k = column(name);
    for (const auto& r : rows) out.push_back(r.at(k));
    return out;
  }
  [[nodiscard]] std::vector<double> numbers(const std::string& name) const {
    std::vector<double> out;
    for (const auto& cell : text(name))
      out.push_back(cell.empty() ? std::nan("") : std::stod(cell));
    return out;
  }
};

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cells.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells.emplace_back();
    } else if (c != '\r') {
      cells.back() += c;
    }
  }
  return cells;
}

Csv read_csv(const fs::path& path) {
  Csv t;
  std::istringstream in(read_text_file(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (t.header.empty()) {
      t.header = split_csv_line(line);
    } else {
      t.rows.push_back(split_csv_line(line));
    }
  }
  EXPECT_FALSE(t.header.empty()) << path;
  return t;
}

/// The rows of a figure CSV for one series (or marker label) of one kind, in file order.
struct FigureRows {
  std::vector<double> x, y, y_low, y_high;
};
FigureRows figure_rows(const Csv& fig, const std::string& kind, const std::string& series,
                       const std::string& panel = "0") {
  FigureRows out;
  const auto kinds = fig.text("kind"), names = fig.text("series"), panels = fig.text("panel");
  const auto x = fig.numbers("x"), y = fig.numbers("y"), lo = fig.numbers("y_low"),
             hi = fig.numbers("y_high");
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    if (kinds[i] != kind || names[i] != series || panels[i] != panel) continue;
    out.x.push_back(x[i]);
    out.y.push_back(y[i]);
    out.y_low.push_back(lo[i]);
    out.y_high.push_back(hi[i]);
  }
  return out;
}

/// Equal to the 10 significant digits of the figure CSV (see the top of the file); both empty
/// (NaN) counts as equal.
void expect_same(const std::vector<double>& shown, const std::vector<double>& file,
                 const std::string& what) {
  ASSERT_EQ(shown.size(), file.size()) << what;
  for (std::size_t i = 0; i < shown.size(); ++i) {
    if (std::isnan(file[i])) {
      EXPECT_TRUE(std::isnan(shown[i])) << what << " row " << i;
      continue;
    }
    EXPECT_LE(std::abs(shown[i] - file[i]), 1e-9 * std::abs(file[i]) + 1e-300)
        << what << " row " << i << ": figure " << shown[i] << ", file " << file[i];
  }
}

/// value -/+ stderr as the figure's error bounds (scale: |value| + |stderr|, against the
/// cancellation of a small difference).
void expect_bounds(const FigureRows& rows, const std::vector<double>& value,
                   const std::vector<double>& stderr_value, const std::string& what) {
  ASSERT_EQ(rows.y_low.size(), value.size()) << what;
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (std::isnan(value[i]) || std::isnan(stderr_value[i])) {  // no stderr: empty bounds
      EXPECT_TRUE(std::isnan(rows.y_low[i]) && std::isnan(rows.y_high[i])) << what << " row " << i;
      continue;
    }
    const double scale = 1e-9 * (std::abs(value[i]) + std::abs(stderr_value[i]));
    EXPECT_NEAR(rows.y_low[i], value[i] - stderr_value[i], scale) << what << " row " << i;
    EXPECT_NEAR(rows.y_high[i], value[i] + stderr_value[i], scale) << what << " row " << i;
  }
}

std::vector<double> pick(const std::vector<double>& v, const std::vector<std::size_t>& rows) {
  std::vector<double> out;
  for (std::size_t r : rows) out.push_back(v[r]);
  return out;
}

/// Row indices per distinct text of `column`, in order of first appearance.
std::vector<std::pair<std::string, std::vector<std::size_t>>> groups(const Csv& t,
                                                                     const std::string& column) {
  std::vector<std::pair<std::string, std::vector<std::size_t>>> out;
  const auto keys = t.text(column);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    auto it =
        std::find_if(out.begin(), out.end(), [&](const auto& g) { return g.first == keys[i]; });
    if (it == out.end()) {
      out.push_back({keys[i], {i}});
    } else {
      it->second.push_back(i);
    }
  }
  return out;
}

// --- inputs ------------------------------------------------------------------------------

double arrhenius_eta0(double t_C) {
  return 0.1 * std::exp(3000.0 * (1.0 / (t_C + kC2K) - 1.0 / (35.0 + kC2K)));
}
double wyart_cates(double sigma) {  // phi 0.50, phi_0 0.64, phi_m 0.58, sigma* 10 Pa
  const double f = -std::expm1(-sigma / 10.0);
  const double g = 1.0 - 0.5 / (f * 0.58 + (1.0 - f) * 0.64);
  return 1.0 / (g * g);
}
using test_data::maxwell_modulus;

std::string flow_line(double rate, double stress, double t_C) {
  char line[256];
  std::snprintf(line, sizeof line, "%.10g,%.10g,%.10g,%.10g,%.4f\n", rate, stress, stress / rate,
                stress / kStressPerTorque, t_C);
  return line;
}
constexpr const char* kFlowHeader =
    "shear rate [1/s],shear stress [Pa],viscosity [Pa s],torque [N m],temperature [C]\n";

class ReportFlowCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::scratch_dir("report_flow_cli"));
    const fs::path& d = *dir_;
    std::mt19937_64 rng(4);
    std::normal_distribution<double> z(0.0, 1.0);
    // Solvent: Newtonian, 0.5 % noise, 4 temperatures x 11 rates.
    std::vector<std::string> eta0_args = {"eta0"};
    for (double t : {15.0, 25.0, 35.0, 45.0}) {
      std::string s = kFlowHeader;
      for (int i = 0; i < 11; ++i) {
        const double rate = 0.1 * std::pow(10.0, 3.0 * i / 10.0);
        s += flow_line(rate, arrhenius_eta0(t) * rate * (1.0 + 0.005 * z(rng)), t);
      }
      const fs::path p = d / ("solvent_" + std::to_string(static_cast<int>(t)) + "C.csv");
      write_text(p, s);
      eta0_args.push_back(p.string());
    }
    eta0_args.insert(eta0_args.end(),
                     {"--model", "arrhenius", "--tref", "35", "--out", (d / "eta0").string()});
    run_or_fail(eta0_args);
    // Frequency sweeps shifted by WLF (C1 8, C2 120 K, 30 degC), 4 temperatures x 9 points.
    std::vector<std::string> mc_args = {"mastercurve"};
    for (double t : {10.0, 30.0, 50.0, 70.0}) {
      const double a = std::pow(10.0, -8.0 * (t - 30.0) / (120.0 + t - 30.0));
      std::string s =
          "Angular frequency [rad/s],Storage modulus [Pa],Loss modulus [Pa],Temperature [C]\n";
      for (int i = 0; i < 9; ++i) {
        const double w = 0.1 * std::pow(10.0, 3.0 * i / 8.0);
        char line[256];
        std::snprintf(line, sizeof line, "%.8g,%.8g,%.8g,%.2f\n", w,
                      maxwell_modulus(a * w, false) * std::exp(0.01 * z(rng)),
                      maxwell_modulus(a * w, true) * std::exp(0.01 * z(rng)), t);
        s += line;
      }
      const fs::path p = d / ("sweep_" + std::to_string(static_cast<int>(t)) + "C.csv");
      write_text(p, s);
      mc_args.push_back(p.string());
    }
    mc_args.insert(mc_args.end(), {"--x", "Angular frequency", "--y", "Storage modulus", "--y2",
                                   "Loss modulus", "--tref", "30", "--out", (d / "mc").string()});
    run_or_fail(mc_args);
    // Suspension at controlled stress through the solvent model, 2 temperatures x 15 points.
    std::vector<std::string> onset_args = {"onset"};
    for (double t : {20.0, 40.0}) {
      std::string s = kFlowHeader;
      for (int i = 0; i < 15; ++i) {
        const double sigma = 0.1 * std::pow(10.0, 4.0 * i / 14.0);
        const double eta = arrhenius_eta0(t) * wyart_cates(sigma) * std::exp(0.02 * z(rng));
        s += flow_line(sigma / eta, sigma, t);
      }
      const fs::path p = d / ("susp_" + std::to_string(static_cast<int>(t)) + "C.csv");
      write_text(p, s);
      onset_args.push_back(p.string());
    }
    onset_args.insert(onset_args.end(), {"--solvent", (d / "eta0" / "summary.json").string(),
                                         "--phi", "0.5", "--out", (d / "onset").string()});
    run_or_fail(onset_args);
    // Two synthetic reversal files read off together.
    const std::string profile =
        (testing::source_dir() / "calibration" / "ares_g2_cone25mm_0.1rad.toml").string();
    std::vector<std::string> rev_args = {"reversal"};
    for (const char* rate : {"1", "4"}) {
      const fs::path p = d / (std::string("rev_") + rate + "per_s.csv");
      run_or_fail({"synth",         "reversal",
                   "--profile",     profile,
                   "--out",         p.string(),
                   "--truth",       (d / (std::string("truth_") + rate + ".json")).string(),
                   "--rate",        rate,
                   "--legs",        "3",
                   "--amplitude",   "5",
                   "--sample-rate", "1000",
                   "--eta0",        "0.05",
                   "--eta-h",       "8",
                   "--eta-c",       "1"});
      rev_args.push_back(p.string());
    }
    rev_args.insert(rev_args.end(),
                    {"--profile", profile, "--eta0", "0.05", "--out", (d / "rev").string()});
    run_or_fail(rev_args);

    auto r =
        run_shearrev({"report", (d / "eta0").string(), (d / "mc").string(), (d / "onset").string(),
                      (d / "rev").string(), "--out", (d / "out" / "report.html").string()});
    report_ = new testing::RunResult(r);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete report_;
  }
  static void run_or_fail(const std::vector<std::string>& args) {
    fs::create_directories(*dir_ / "out");
    auto r = run_shearrev(args);
    if (r.exit_code != 0) {
      ADD_FAILURE() << "shearrev " << args.front() << " failed: " << r.stderr_text;
    }
  }
  void SetUp() override { ASSERT_EQ(report_->exit_code, 0) << report_->stderr_text; }

  /// The figure CSV whose stem ends with "-<name>" in the section whose stem starts with
  /// `section_prefix`; fails when there is not exactly one.
  static fs::path figure(const std::string& section_prefix, const std::string& name) {
    std::vector<fs::path> found;
    for (const auto& e : fs::directory_iterator(*dir_ / "out" / "report_files")) {
      const std::string stem = e.path().stem().string();
      if (e.path().extension() == ".csv" && stem.rfind(section_prefix, 0) == 0 &&
          stem.size() > name.size() + 1 &&
          stem.compare(stem.size() - name.size() - 1, std::string::npos, "-" + name) == 0) {
        found.push_back(e.path());
      }
    }
    EXPECT_EQ(found.size(), 1u) << section_prefix << "...-" << name;
    if (found.empty()) return {};
    for (const char* ext : {".svg", ".png"}) {
      fs::path other = found[0];
      other.replace_extension(ext);
      EXPECT_TRUE(fs::is_regular_file(other) && fs::file_size(other) > 0) << other;
    }
    return found[0];
  }

  static fs::path* dir_;
  static testing::RunResult* report_;
};
fs::path* ReportFlowCli::dir_ = nullptr;
testing::RunResult* ReportFlowCli::report_ = nullptr;

TEST_F(ReportFlowCli, ShowsEveryResultWithItsFiguresAndNoMissingFile) {
  const std::string html = read_text_file(*dir_ / "out" / "report.html");
  for (const char* kind : {"shearrev.eta0.v1", "shearrev.mastercurve.v1", "shearrev.onset.v1",
                           "reversal rates", "shearrev.reversal.v1"}) {
    EXPECT_NE(html.find(std::string("data-kind=\"") + kind + "\""), std::string::npos) << kind;
  }
  // Every line the report draws comes from a table the commands wrote: no "no X.csv" note.
  EXPECT_EQ(report_->stdout_text.find("note: "), std::string::npos) << report_->stdout_text;
  EXPECT_TRUE(report_->stderr_text.empty()) << report_->stderr_text;
  for (const auto& [section, name] : std::vector<std::pair<std::string, std::string>>{
           {"solvent-viscosity", "eta0"},
           {"master-curve-mc", "shift-factors"},
           {"master-curve-mc", "flow-curves"},
           {"master-curve-mc", "master-curve"},
           {"onset-stress", "wyart-cates"},
           {"reversal-components-against-rate-rev", "components"},
           {"reversal-components-against-rate-rev", "eta-rev-all"},
           {"reversal-read-off-rev-1per-s", "eta-rev"},
           {"reversal-read-off-rev-1per-s", "trace"},
           {"reversal-read-off-rev-4per-s", "eta-rev"}}) {
    EXPECT_FALSE(figure(section, name).empty()) << section << " " << name;
  }
}

TEST_F(ReportFlowCli, Eta0FigureHoldsEta0CsvAndModelCurveCsv) {
  const Csv fig = read_csv(figure("solvent-viscosity", "eta0"));
  const Csv eta0 = read_csv(*dir_ / "eta0" / "eta0.csv");
  const FigureRows points = figure_rows(fig, "points", "plateaus");
  expect_same(points.x, eta0.numbers("temperature_C"), "plateau T");
  expect_same(points.y, eta0.numbers("eta0_Pa_s"), "plateau eta0");
  expect_bounds(points, eta0.numbers("eta0_Pa_s"), eta0.numbers("eta0_Pa_s_stderr"),
                "plateau stderr");
  ASSERT_TRUE(fs::exists(*dir_ / "eta0" / "model_curve.csv")) << "shearrev eta0 writes it";
  const Csv model = read_csv(*dir_ / "eta0" / "model_curve.csv");
  EXPECT_EQ(model.rows.size(), 101u);
  const FigureRows line = figure_rows(fig, "line", "arrhenius fit");
  expect_same(line.x, model.numbers("temperature_C"), "model T");
  expect_same(line.y, model.numbers("eta0_model_Pa_s"), "model eta0");
}

TEST_F(ReportFlowCli, ShiftFactorFigureHoldsShiftsCsvAndShiftLawCurveCsv) {
  const Csv fig = read_csv(figure("master-curve-mc", "shift-factors"));
  const Csv shifts = read_csv(*dir_ / "mc" / "shifts.csv");
  const FigureRows a = figure_rows(fig, "points", "log10 a_T");
  expect_same(a.x, shifts.numbers("temperature_C"), "shift T");
  expect_same(a.y, shifts.numbers("log10_aT"), "log10 aT");
  expect_bounds(a, shifts.numbers("log10_aT"), shifts.numbers("log10_aT_stderr"),
                "log10 aT stderr");
  ASSERT_TRUE(fs::exists(*dir_ / "mc" / "shift_law_curve.csv")) << "shearrev mastercurve writes it";
  const Csv laws = read_csv(*dir_ / "mc" / "shift_law_curve.csv");
  EXPECT_EQ(laws.rows.size(), 101u);
  for (const auto& [series, column] : std::vector<std::pair<std::string, std::string>>{
           {"WLF fit", "log10_aT_wlf"}, {"Arrhenius fit", "log10_aT_arrhenius"}}) {
    const FigureRows line = figure_rows(fig, "line", series);
    expect_same(line.x, laws.numbers("temperature_C"), series + " T");
    expect_same(line.y, laws.numbers(column), series);
  }
  // The reference temperature marked.
  const FigureRows tref = figure_rows(fig, "vline", "T_ref");
  ASSERT_EQ(tref.x.size(), 1u);
  EXPECT_EQ(tref.x[0], 30.0);
}

TEST_F(ReportFlowCli, MasterCurveFiguresHoldMasterCurveCsvPerState) {
  const Csv mc = read_csv(*dir_ / "mc" / "master_curve.csv");
  const Csv raw = read_csv(figure("master-curve-mc", "flow-curves"));
  const Csv shifted = read_csv(figure("master-curve-mc", "master-curve"));
  const auto by_state = groups(mc, "temperature_C");
  ASSERT_EQ(by_state.size(), 4u);
  for (const auto& [key, rows] : by_state) {
    const std::string name = key + " °C";
    const FigureRows r = figure_rows(raw, "linepoints", name);
    expect_same(r.x, pick(mc.numbers("x"), rows), name + " x");
    expect_same(r.y, pick(mc.numbers("y"), rows), name + " y");
    const FigureRows s = figure_rows(shifted, "points", name);
    expect_same(s.x, pick(mc.numbers("x_reduced"), rows), name + " x_reduced");
    expect_same(s.y, pick(mc.numbers("y_reduced"), rows), name + " y_reduced");
  }
}

TEST_F(ReportFlowCli, WyartCatesFigureHoldsFitCurveModelCurveAndOnsetCsv) {
  const Csv fig = read_csv(figure("onset-stress", "wyart-cates"));
  const Csv fit = read_csv(*dir_ / "onset" / "fit_curve.csv");
  const Csv model = read_csv(*dir_ / "onset" / "model_curve.csv");
  const auto model_states = groups(model, "temperature_C");
  const auto fit_states = groups(fit, "temperature_C");
  ASSERT_EQ(fit_states.size(), 2u);
  for (const auto& [key, rows] : fit_states) {
    const std::string label = key + " °C";
    const FigureRows data = figure_rows(fig, "points", label + " data");
    expect_same(data.x, pick(fit.numbers("stress_Pa"), rows), label + " stress");
    expect_same(data.y, pick(fit.numbers("eta_r"), rows), label + " eta_r");
    expect_bounds(data, pick(fit.numbers("eta_r"), rows), pick(fit.numbers("eta_r_stderr"), rows),
                  label + " eta_r stderr");
    const FigureRows residual = figure_rows(fig, "points", key, "1");
    expect_same(residual.y, pick(fit.numbers("residual"), rows), label + " residual");
    const std::string state = key;  // clang 14 cannot capture a structured binding
    const auto m = std::find_if(model_states.begin(), model_states.end(),
                                [&](const auto& g) { return g.first == state; });
    ASSERT_NE(m, model_states.end()) << key;
    const FigureRows line = figure_rows(fig, "line", label + " Wyart–Cates fit");
    expect_same(line.x, pick(model.numbers("stress_Pa"), m->second), label + " model stress");
    expect_same(line.y, pick(model.numbers("eta_r_model"), m->second), label + " model eta_r");
  }
  // sigma* of every state marked where onset.csv puts it.
  const Csv onset = read_csv(*dir_ / "onset" / "onset.csv");
  const auto kinds = fig.text("kind");
  std::vector<double> marked;
  const auto x = fig.numbers("x");
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    if (kinds[i] == "vline") marked.push_back(x[i]);
  }
  expect_same(marked, onset.numbers("sigma_star_Pa"), "sigma*");
}

TEST_F(ReportFlowCli, ReversalFiguresHoldRatesCsvAndEtaRevCsv) {
  const Csv rates = read_csv(*dir_ / "rev" / "rates.csv");
  const Csv fig = read_csv(figure("reversal-components-against-rate-rev", "components"));
  for (const auto& [series, column] :
       std::vector<std::pair<std::string, std::string>>{{"η_∞ (steady)", "eta_inf"},
                                                        {"η_H (hydrodynamic)", "eta_H"},
                                                        {"η_C (contact)", "eta_C"}}) {
    const FigureRows r = figure_rows(fig, "linepoints", series);
    expect_same(r.x, rates.numbers("shear_rate_1_per_s"), series + " rate");
    expect_same(r.y, rates.numbers(column), series);
    expect_bounds(r, rates.numbers(column), rates.numbers(column + "_stderr"), series + " stderr");
  }
  for (const char* stem : {"rev_1per_s", "rev_4per_s"}) {
    const Csv curve = read_csv(*dir_ / "rev" / stem / "eta_rev.csv");
    std::string section = std::string("reversal-read-off-") + stem;
    std::replace(section.begin(), section.end(), '_', '-');
    const Csv f = read_csv(figure(section, "eta-rev"));
    const auto sign = curve.numbers("rate_sign");
    std::vector<std::size_t> positive, negative;
    for (std::size_t i = 0; i < sign.size(); ++i) (sign[i] > 0 ? positive : negative).push_back(i);
    ASSERT_FALSE(positive.empty() && negative.empty()) << stem;
    for (const auto& [suffix, rows] :
         {std::pair{", to positive rate", positive}, std::pair{", to negative rate", negative}}) {
      if (rows.empty()) continue;
      // The per-input curve is named by the read-off's prefix; find it by suffix.
      std::string series;
      for (const auto& s : f.text("series")) {
        if (s.size() >= std::string(suffix).size() &&
            s.compare(s.size() - std::string(suffix).size(), std::string::npos, suffix) == 0) {
          series = s;
        }
      }
      ASSERT_FALSE(series.empty()) << stem << suffix;
      const FigureRows r = figure_rows(f, "line", series);
      expect_same(r.x, pick(curve.numbers("strain"), rows), std::string(stem) + " strain");
      expect_same(r.y, pick(curve.numbers("eta_rev"), rows), std::string(stem) + " eta_rev");
      expect_bounds(r, pick(curve.numbers("eta_rev"), rows),
                    pick(curve.numbers("eta_rev_stderr"), rows), std::string(stem) + " stderr");
    }
  }
}

}  // namespace
}  // namespace shearrev
