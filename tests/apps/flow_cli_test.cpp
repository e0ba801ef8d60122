// End-to-end tests of `shearrev eta0`, `shearrev mastercurve` and `shearrev onset` (issue 4
// sections 2-4): synthetic files with known truth go in, the commands' contract files come out,
// and the truth is recovered within the standard errors the commands report.
//
// The synthetic data are written here from closed-form truth (Arrhenius/VFT eta0(T), the
// Wyart-Cates eta_r(sigma), a Maxwell-mode spectrum shifted by WLF factors) rather than with
// lib/flow/synthetic: the apps tests link lib/io only, and an independent generator is also
// an independent check of the formulas the commands fit.
//
// Tolerances: |fit - truth| < 4 stderr (the reported standard error; a correct fit fails this
// with probability < 1e-4 per parameter) unless stated otherwise; every RNG is seeded.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "maxwell_spectrum.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using shearrev::testing::read_text_file;
using testing::run_shearrev;

constexpr double kC2K = 273.15;
constexpr double kStressPerTorque = 2.445e5;  // 25 mm cone [Pa per N m]

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}
json read_json(const fs::path& path) { return json::parse(read_text_file(path)); }
void append(std::vector<std::string>& args, std::initializer_list<std::string> more) {
  args.insert(args.end(), more.begin(), more.end());
}

/// A CSV table: header names and rows of cells (no quoting needed for our outputs' numbers).
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  [[nodiscard]] std::size_t column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  [[nodiscard]] double number(std::size_t row, const std::string& name) const {
    const std::string& c = rows[row][column(name)];
    return c.empty() ? std::nan("") : std::stod(c);
  }
};
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}
Table read_csv(const fs::path& path) {
  Table t;
  std::istringstream in(read_text_file(path));
  std::string line;
  if (std::getline(in, line)) t.header = split(line);
  while (std::getline(in, line)) {
    if (!line.empty()) t.rows.push_back(split(line));
  }
  return t;
}

/// No output may hold NaN or infinity: no CSV cell spells one, every JSON number is finite.
void expect_finite_json(const json& j, const std::string& where) {
  if (j.is_number_float()) {
    EXPECT_TRUE(std::isfinite(j.get<double>())) << where;
  } else if (j.is_structured()) {
    for (const auto& [k, v] : j.items()) expect_finite_json(v, where + "/" + k);
  }
}
void expect_no_nan(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".json") {
      expect_finite_json(read_json(e.path()), e.path().string());
      continue;
    }
    std::istringstream in(read_text_file(e.path()));
    for (std::string line; std::getline(in, line);) {
      for (std::string cell : split(line)) {
        for (char& c : cell) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        EXPECT_TRUE(cell.find("nan") == std::string::npos && cell.find("inf") == std::string::npos)
            << "'" << cell << "' in " << e.path();
      }
    }
  }
}

// --- truth -------------------------------------------------------------------------------

/// Arrhenius eta0(T) [Pa s], T in degC.
struct Arrhenius {
  double eta_ref_Pa_s = 0.1;
  double Ea_over_R_K = 3000.0;
  double T_ref_C = 35.0;
  [[nodiscard]] double operator()(double t_C) const {
    return eta_ref_Pa_s * std::exp(Ea_over_R_K * (1.0 / (t_C + kC2K) - 1.0 / (T_ref_C + kC2K)));
  }
};

/// Wyart-Cates eta_r(sigma), f = 1 - exp(-sigma/sigma*), A = 1 (docs/physics.md section 5).
struct WyartCates {
  double phi = 0.50;
  double phi_0 = 0.64;
  double phi_m = 0.58;
  double sigma_star_Pa = 10.0;
  [[nodiscard]] double operator()(double sigma) const {
    const double f = -std::expm1(-sigma / sigma_star_Pa);
    const double phi_j = f * phi_m + (1.0 - f) * phi_0;
    const double g = 1.0 - phi / phi_j;
    return 1.0 / (g * g);
  }
  /// The stress [Pa] where d ln eta_r / d ln sigma first reaches `slope` (bisection on a
  /// central difference; the slope rises monotonically through the onset).
  [[nodiscard]] double onset_stress(double slope) const {
    auto d = [&](double s) {
      const double h = 1e-4;
      return (std::log((*this)(s * std::exp(h))) - std::log((*this)(s * std::exp(-h)))) / (2 * h);
    };
    double lo = 1e-3 * sigma_star_Pa, hi = sigma_star_Pa;
    for (int i = 0; i < 100; ++i) {
      const double m = std::sqrt(lo * hi);
      (d(m) < slope ? lo : hi) = m;
    }
    return lo;
  }
};

/// A point as a rheometer file holds it.
struct Point {
  double rate, stress, viscosity, torque;
};

/// One delimited file per state: shear rate, stress, viscosity, torque and a temperature column.
void write_flow_file(const fs::path& path, double temperature_C, const std::vector<Point>& pts) {
  std::string s =
      "shear rate [1/s],shear stress [Pa],viscosity [Pa s],torque [N m],temperature [C]\n";
  char line[256];
  for (const auto& p : pts) {
    std::snprintf(line, sizeof line, "%.10g,%.10g,%.10g,%.10g,%.4f\n", p.rate, p.stress,
                  p.viscosity, p.torque, temperature_C);
    s += line;
  }
  write_text(path, s);
}

/// A Newtonian solvent as measured at controlled rates: stress = eta0 rate (1 + 0.5 % noise) plus
/// a torque noise of 2 nN m, so the lowest rates fall below the 0.1 uN m resolution and some
/// go negative; those must be flagged, not fitted.
std::vector<Point> newtonian_points(double eta0, std::mt19937_64& rng) {
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<Point> pts;
  for (int i = 0; i < 21; ++i) {
    const double rate = 1e-3 * std::pow(10.0, 5.0 * i / 20.0);
    const double torque = eta0 * rate * (1.0 + 0.005 * z(rng)) / kStressPerTorque + 2e-9 * z(rng);
    const double stress = torque * kStressPerTorque;
    pts.push_back({rate, stress, stress / rate, torque});
  }
  return pts;
}

/// A suspension flow curve at controlled stresses: eta = eta0 eta_r(sigma) exp(2 % noise).
std::vector<Point> wc_points(const WyartCates& wc, double eta0, std::mt19937_64& rng,
                             double lo = 0.1, double hi = 1000.0, int n = 30) {
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<Point> pts;
  for (int i = 0; i < n; ++i) {
    const double sigma = lo * std::pow(hi / lo, static_cast<double>(i) / (n - 1));
    const double eta = eta0 * wc(sigma) * std::exp(0.02 * z(rng));
    pts.push_back({sigma / eta, sigma, eta, sigma / kStressPerTorque});
  }
  return pts;
}

class FlowCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Newtonian solvent files at `temps` following `eta0`; returns their paths.
  template <typename Eta0>
  std::vector<std::string> solvent_files(const std::vector<double>& temps, const Eta0& eta0,
                                         std::uint64_t seed = 7) {
    std::mt19937_64 rng(seed);
    std::vector<std::string> paths;
    for (double t : temps) {
      const fs::path p = dir_ / ("solvent_" + std::to_string(static_cast<int>(t)) + "C.csv");
      write_flow_file(p, t, newtonian_points(eta0(t), rng));
      paths.push_back(p.string());
    }
    return paths;
  }

  fs::path dir_;
};

void expect_within_stderr(const json& p, double truth, double k = 4.0) {
  ASSERT_TRUE(p["value"].is_number()) << p;
  ASSERT_TRUE(p["stderr"].is_number()) << p;
  const double v = p["value"].get<double>(), se = p["stderr"].get<double>();
  EXPECT_GT(se, 0.0) << p;
  EXPECT_LT(std::abs(v - truth), k * se) << "value " << v << " truth " << truth << " stderr " << se;
}

// --- eta0 ---------------------------------------------------------------------------------

TEST_F(FlowCli, Eta0RecoversArrheniusParametersAndFlagsSubResolutionPoints) {
  const Arrhenius truth;
  auto args = solvent_files({10, 20, 30, 40, 50, 60}, truth);
  const fs::path out = dir_ / "eta0";
  args.insert(args.begin(), "eta0");
  append(args, {"--model", "arrhenius", "--tref", "35", "--out"});
  args.push_back(out.string());
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  // The low-rate points below 0.1 uN m are flagged and said so.
  EXPECT_NE(r.stderr_text.find("below torque resolution"), std::string::npos) << r.stderr_text;

  const Table csv = read_csv(out / "eta0.csv");
  EXPECT_EQ(csv.header, (std::vector<std::string>{"temperature_C", "eta0_Pa_s", "eta0_Pa_s_stderr",
                                                  "n_points"}));
  ASSERT_EQ(csv.rows.size(), 6u);
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    const double t = csv.number(i, "temperature_C");
    // Each plateau within 4 of its own stderr of the truth, from fewer than all 21 points.
    EXPECT_LT(std::abs(csv.number(i, "eta0_Pa_s") - truth(t)),
              4.0 * csv.number(i, "eta0_Pa_s_stderr"))
        << "T = " << t;
    EXPECT_LT(csv.number(i, "n_points"), 21.0);
    EXPECT_GE(csv.number(i, "n_points"), 8.0);
  }
  const json s = read_json(out / "summary.json");
  EXPECT_EQ(s["model"], "arrhenius");
  expect_within_stderr(s["parameters"]["Ea_over_R_K"], truth.Ea_over_R_K);
  expect_within_stderr(s["parameters"]["eta_ref_Pa_s"], truth.eta_ref_Pa_s);
  EXPECT_DOUBLE_EQ(s["parameters"]["T_ref_C"]["value"].get<double>(), 35.0);
  EXPECT_EQ(s["parameters"]["Ea_over_R_K"]["unit"], "K");
  EXPECT_TRUE(s["rms_ln_residual"].is_number());
  EXPECT_LT(s["rms_ln_residual"].get<double>(), 0.02);  // 0.5 % point noise, medians of ~10
  ASSERT_EQ(s["provenance"]["inputs"].size(), 6u);
  EXPECT_EQ(s["provenance"]["inputs"][0]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(s["provenance"]["tool_version"].get<std::string>().empty(), false);
  // The figure line: 101 rows over 10..60 C, each the fitted law (the truth within 2 %: the fit
  // recovers eta_ref and Ea/R to well under 1 % with 0.5 % point noise).
  const Table line = read_csv(out / "model_curve.csv");
  EXPECT_EQ(line.header, (std::vector<std::string>{"temperature_C", "eta0_model_Pa_s"}));
  ASSERT_EQ(line.rows.size(), 101u);
  EXPECT_DOUBLE_EQ(line.number(0, "temperature_C"), 10.0);
  EXPECT_DOUBLE_EQ(line.number(100, "temperature_C"), 60.0);
  for (std::size_t i = 0; i < line.rows.size(); ++i) {
    const double t = line.number(i, "temperature_C");
    EXPECT_NEAR(line.number(i, "eta0_model_Pa_s") / truth(t), 1.0, 0.02) << "T = " << t;
  }
  expect_no_nan(out);
}

TEST_F(FlowCli, Eta0VftWithAFixedT0RecoversAAndBUnderTheContractNames) {
  const double A = 2e-4, B = 900.0, T0 = 160.0;
  auto vft = [&](double t_C) { return A * std::exp(B / (t_C + kC2K - T0)); };
  auto args = solvent_files({0, 15, 30, 45, 60, 75}, vft, 11);
  const fs::path out = dir_ / "vft";
  args.insert(args.begin(), "eta0");
  append(args, {"--model", "vft", "--T0", "160", "--out"});
  args.push_back(out.string());
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = read_json(out / "summary.json");
  EXPECT_EQ(s["model"], "vft");
  const json& p = s["parameters"];
  ASSERT_TRUE(p.contains("A") && p.contains("B_K") && p.contains("T0_K")) << p;
  expect_within_stderr(p["A"], A);
  expect_within_stderr(p["B_K"], B);
  EXPECT_DOUBLE_EQ(p["T0_K"]["value"].get<double>(), T0);
  EXPECT_TRUE(p["T0_K"]["fixed"].get<bool>());
}

// --- onset --------------------------------------------------------------------------------

TEST_F(FlowCli, OnsetThroughTheEta0ModelRecoversSigmaStarPerTemperature) {
  // Solvent first (its summary.json is the --solvent model), then a sweep through the same
  // eta0(T): stress-controlled onset, so sigma* = 10 Pa at every temperature.
  const Arrhenius eta0;
  auto solvent = solvent_files({5, 15, 25, 35, 45}, eta0);
  solvent.insert(solvent.begin(), "eta0");
  append(solvent, {"--model", "arrhenius", "--out"});
  solvent.push_back((dir_ / "solvent").string());
  ASSERT_EQ(run_shearrev(solvent).exit_code, 0);

  const WyartCates wc;
  std::mt19937_64 rng(3);
  std::vector<std::string> args = {"onset"};
  for (double t : {10.0, 25.0, 40.0}) {
    const fs::path p = dir_ / ("susp_" + std::to_string(static_cast<int>(t)) + "C.csv");
    write_flow_file(p, t, wc_points(wc, eta0(t), rng));
    args.push_back(p.string());
  }
  const fs::path out = dir_ / "onset";
  append(args, {"--solvent", (dir_ / "solvent" / "summary.json").string(), "--phi",
                std::string("0.5"), "--out", out.string()});
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const Table csv = read_csv(out / "onset.csv");
  EXPECT_EQ(csv.header,
            (std::vector<std::string>{"temperature_C", "sigma_star_Pa", "sigma_star_Pa_stderr",
                                      "onset_stress_Pa", "onset_stress_Pa_stderr"}));
  ASSERT_EQ(csv.rows.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const double se = csv.number(i, "sigma_star_Pa_stderr");
    EXPECT_GT(se, 0.0);
    EXPECT_LT(std::abs(csv.number(i, "sigma_star_Pa") - wc.sigma_star_Pa), 4.0 * se);
    // The onset read from the data is where the slope d ln eta_r / d ln sigma reaches 0.1: for
    // this WC curve 1.62 Pa, well below sigma*. The local 5-point slope smooths the curve
    // (a bias the bootstrap does not see), so allow 25 % on top of 4 stderr.
    const double truth = wc.onset_stress(0.1);
    EXPECT_NEAR(truth, 1.62, 0.01);
    EXPECT_LT(std::abs(csv.number(i, "onset_stress_Pa") - truth),
              0.25 * truth + 4.0 * csv.number(i, "onset_stress_Pa_stderr"));
  }
  const json s = read_json(out / "summary.json");
  ASSERT_EQ(s["states"].size(), 3u);
  for (const auto& st : s["states"]) {
    const json& p = st["wyart_cates"]["parameters"];
    expect_within_stderr(p["phi_0"], wc.phi_0);
    expect_within_stderr(p["phi_m"], wc.phi_m);
    EXPECT_FALSE(st["wyart_cates"]["solver"]["termination"].get<std::string>().empty());
    EXPECT_TRUE(st["wyart_cates"]["starts"].is_array());
    EXPECT_TRUE(st["wyart_cates"]["starts_disagree"].is_boolean());
    // eta0 came from the model at the state's temperature, within 2 % of the truth.
    EXPECT_NEAR(st["eta0_Pa_s"].get<double>() / eta0(st["temperature_C"].get<double>()), 1.0, 0.02);
  }
  // The figure data: every point with its model value; ln residuals of the 2 % noise.
  const Table fit = read_csv(out / "fit_curve.csv");
  EXPECT_EQ(fit.header,
            (std::vector<std::string>{"temperature_C", "stress_Pa", "eta_r", "eta_r_stderr",
                                      "eta_r_model", "residual", "flags"}));
  ASSERT_EQ(fit.rows.size(), 90u);
  double ss = 0.0;
  for (std::size_t i = 0; i < fit.rows.size(); ++i) ss += std::pow(fit.number(i, "residual"), 2);
  EXPECT_LT(std::sqrt(ss / 90.0), 0.03);  // noise sd 0.02 in ln eta
  EXPECT_EQ(read_csv(out / "model_curve.csv").rows.size(), 300u);
  expect_no_nan(out);
}

TEST_F(FlowCli, OnsetWithoutPhiFitsTheRatiosAndMatchesASimulatedCurve) {
  const WyartCates wc;
  std::mt19937_64 rng(5);
  const fs::path data = dir_ / "susp_20C.csv";
  write_flow_file(data, 20.0, wc_points(wc, 0.5, rng));
  // The "simulation": the same WC curve in reduced stress sigma / sigma0 with sigma0 = 4 Pa.
  const double sigma0 = 4.0, radius = 1e-6;
  std::string sim = "stress_reduced,eta_r,eta_r_stderr\n";
  for (int i = 0; i < 40; ++i) {
    const double sr = 0.01 * std::pow(10.0, 5.0 * i / 39.0);
    sim += std::to_string(sr) + "," + std::to_string(wc(sr * sigma0)) + ",0.01\n";
  }
  write_text(dir_ / "sim.csv", sim);
  const fs::path out = dir_ / "onset";
  const auto r =
      run_shearrev({"onset", data.string(), "--eta0", "0.5", "--sim", (dir_ / "sim.csv").string(),
                    "--radius-m", "1e-6", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const Table csv = read_csv(out / "onset.csv");
  ASSERT_EQ(csv.rows.size(), 1u);
  for (const char* c :
       {"sigma0_Pa", "sigma0_Pa_stderr", "critical_load_N", "critical_load_N_stderr"}) {
    EXPECT_NE(std::find(csv.header.begin(), csv.header.end(), c), csv.header.end()) << c;
  }
  EXPECT_LT(std::abs(csv.number(0, "sigma0_Pa") - sigma0), 4.0 * csv.number(0, "sigma0_Pa_stderr"));
  EXPECT_NEAR(csv.number(0, "critical_load_N") / (csv.number(0, "sigma0_Pa") * radius * radius),
              1.0, 1e-6);
  const double se = csv.number(0, "sigma_star_Pa_stderr");
  EXPECT_LT(std::abs(csv.number(0, "sigma_star_Pa") - wc.sigma_star_Pa), 4.0 * se);
  const json s = read_json(out / "summary.json");
  const json& p = s["states"][0]["wyart_cates"]["parameters"];
  expect_within_stderr(p["phi_over_phi_0"], wc.phi / wc.phi_0);
  expect_within_stderr(p["phi_over_phi_m"], wc.phi / wc.phi_m);
  EXPECT_TRUE(s["states"][0]["simulation"]["critical_load_N"].is_number());
  expect_no_nan(out);
}

/// A rates.csv as `shearrev reversal` writes it, from WC truth: each row a steady state at one
/// rate, eta_inf = eta_r(sigma) (2 % noise), eta_H = 40 % of it, eta_C the rest.
std::string wc_rates_csv(const WyartCates& wc, double eta0, double temperature_C,
                         std::mt19937_64& rng) {
  std::normal_distribution<double> z(0.0, 1.0);
  std::string s =
      "input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,eta_H,"
      "eta_H_stderr,eta_C,eta_C_stderr\n";
  char line[512];
  for (int i = 0; i < 16; ++i) {
    const double sigma = 0.2 * std::pow(10.0, 3.5 * i / 15.0);
    const double eta_inf = wc(sigma) * std::exp(0.02 * z(rng));
    const double rate = sigma / (eta_inf * eta0);
    std::snprintf(line, sizeof line,
                  "\"/lab/run %d, T=%g.csv\",%g,%g,%.10g,4,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n",
                  i, temperature_C, temperature_C, eta0, rate, eta_inf, 0.02 * eta_inf,
                  0.4 * eta_inf, 0.01 * eta_inf, 0.6 * eta_inf, 0.015 * eta_inf);
    s += line;
  }
  return s;
}

TEST_F(FlowCli, OnsetReadsAReversalResultDirectoryAndFitsTheChosenComponent) {
  const WyartCates wc;
  std::mt19937_64 rng(9);
  const fs::path rev = dir_ / "reversal_out";
  fs::create_directories(rev);
  write_text(rev / "rates.csv", wc_rates_csv(wc, 0.2, 25.0, rng));
  // No --eta0: the rows carry theirs.
  const fs::path out = dir_ / "onset";
  auto r = run_shearrev({"onset", rev.string(), "--phi", "0.5", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  Table csv = read_csv(out / "onset.csv");
  ASSERT_EQ(csv.rows.size(), 1u);
  EXPECT_DOUBLE_EQ(csv.number(0, "temperature_C"), 25.0);
  EXPECT_LT(std::abs(csv.number(0, "sigma_star_Pa") - wc.sigma_star_Pa),
            4.0 * csv.number(0, "sigma_star_Pa_stderr"));
  json s = read_json(out / "summary.json");
  EXPECT_EQ(s["provenance"]["inputs"][0]["kind"], "reversal rates");
  EXPECT_EQ(s["provenance"]["options"]["component"], "inf");

  // The contact part (60 % of eta_inf here) against the same steady stress: eta_C = 0.6
  // eta_r(sigma) is WC with A = 0.6, so with --fit-amplitude sigma* is recovered again.
  const fs::path out_c = dir_ / "onset_c";
  r = run_shearrev({"onset", (rev / "rates.csv").string(), "--component", "C", "--phi", "0.5",
                    "--fit-amplitude", "--out", out_c.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  s = read_json(out_c / "summary.json");
  const json& p = s["states"][0]["wyart_cates"]["parameters"];
  expect_within_stderr(p["sigma_star_Pa"], wc.sigma_star_Pa);
  expect_within_stderr(p["amplitude"], 0.6);
  EXPECT_EQ(s["provenance"]["options"]["component"], "C");
}

// --- mastercurve ----------------------------------------------------------------------------

using test_data::maxwell_loss;
using test_data::maxwell_storage;

/// WLF log10 aT relative to 30 degC.
double wlf_log10_aT(double t_C) {
  const double C1 = 8.0, C2 = 120.0;
  return -C1 * (t_C - 30.0) / (C2 + t_C - 30.0);
}

/// Frequency sweeps (0.1-100 rad/s, 17 points, 1 % noise) at `temps`, time-temperature
/// superposed with WLF shifts: G(w, T) = G_master(aT w).
std::vector<std::string> tts_files(const fs::path& dir, const std::vector<double>& temps) {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<std::string> paths;
  for (double t : temps) {
    std::string s =
        "Angular frequency [rad/s],Storage modulus [Pa],Loss modulus [Pa],Temperature [C]\n";
    const double a = std::pow(10.0, wlf_log10_aT(t));
    char line[256];
    for (int i = 0; i < 17; ++i) {
      const double w = 0.1 * std::pow(10.0, 3.0 * i / 16.0);
      std::snprintf(line, sizeof line, "%.8g,%.8g,%.8g,%.2f\n", w,
                    maxwell_storage(a * w) * std::exp(0.01 * z(rng)),
                    maxwell_loss(a * w) * std::exp(0.01 * z(rng)), t);
      s += line;
    }
    const fs::path p = dir / ("sweep_" + std::to_string(static_cast<int>(t)) + "C.csv");
    write_text(p, s);
    paths.push_back(p.string());
  }
  return paths;
}

TEST_F(FlowCli, MastercurveRecoversWlfShiftsOfGPrimeAndGDoublePrime) {
  auto args = tts_files(dir_, {0, 10, 20, 30, 40, 50, 60});
  const fs::path out = dir_ / "mc";
  args.insert(args.begin(), "mastercurve");
  append(args, {std::string("--x"), std::string("Angular frequency"), std::string("--y"),
                std::string("Storage modulus"), std::string("--y2"), std::string("Loss modulus"),
                std::string("--tref"), std::string("30"), std::string("--out"), out.string()});
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const Table shifts = read_csv(out / "shifts.csv");
  EXPECT_EQ(shifts.header, (std::vector<std::string>{"temperature_C", "log10_aT", "log10_aT_stderr",
                                                     "log10_bT", "log10_bT_stderr"}));
  ASSERT_EQ(shifts.rows.size(), 7u);
  for (std::size_t i = 0; i < shifts.rows.size(); ++i) {
    const double t = shifts.number(i, "temperature_C");
    const double truth = wlf_log10_aT(t);
    if (std::abs(t - 30.0) < 1e-9) {
      EXPECT_EQ(shifts.number(i, "log10_aT"), 0.0);
      continue;
    }
    EXPECT_LT(std::abs(shifts.number(i, "log10_aT") - truth),
              4.0 * shifts.number(i, "log10_aT_stderr"))
        << "T = " << t;
    EXPECT_EQ(shifts.number(i, "log10_bT"), 0.0);  // no --vertical
  }
  const json s = read_json(out / "summary.json");
  EXPECT_DOUBLE_EQ(s["tref_C"].get<double>(), 30.0);
  const json& w = s["wlf"];
  ASSERT_TRUE(w["C1"].is_number()) << w;
  // The WLF law is fitted by generalised least squares with the shifts' full covariance (they
  // share the reference state's noise and the spline), so its stderr is honest: over 100 seeds
  // of this very scenario
  // (BuildMasterCurve.WlfStderrIsHonestForGPrimeAndGDoublePrimeFittedTogether) C1 is covered 68 %
  // of the time, rms z 1.06. This seed's C1 sits 3.4 stderr high (8.145 +- 0.043; before the full
  // covariance it was ~7 of a 2x too small stderr); bound 4 stderr.
  EXPECT_LT(std::abs(w["C1"].get<double>() - 8.0), 4.0 * w["C1_stderr"].get<double>());
  EXPECT_LT(std::abs(w["C2_K"].get<double>() - 120.0), 4.0 * w["C2_K_stderr"].get<double>());
  std::cout << "WLF C1 " << w["C1"] << " +- " << w["C1_stderr"] << ", C2 " << w["C2_K"] << " +- "
            << w["C2_K_stderr"] << " K (truth 8, 120 K)\n";
  EXPECT_TRUE(s["arrhenius"]["Ea_over_R_K"].is_number());
  EXPECT_TRUE(s["arrhenius"]["Ea_over_R_K_stderr"].is_number());
  // Collapse: S within a few of 1 after shifting, far above before.
  ASSERT_EQ(s["collapse"]["after"].size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_LT(s["collapse"]["after"][k]["S"].get<double>(), 3.0);
    EXPECT_GT(s["collapse"]["before"][k]["S"].get<double>(), 100.0);
  }
  EXPECT_EQ(s["provenance"]["inputs"].size(), 7u);
  // The figure lines: both laws on 101 rows over 0..60 C, 0 at T_ref; WLF near the truth (the
  // same 4 % allowance as C1 and C2 above, in decades of the largest shift, 0.2).
  const Table laws = read_csv(out / "shift_law_curve.csv");
  EXPECT_EQ(laws.header,
            (std::vector<std::string>{"temperature_C", "log10_aT_wlf", "log10_aT_arrhenius"}));
  ASSERT_EQ(laws.rows.size(), 101u);
  EXPECT_DOUBLE_EQ(laws.number(0, "temperature_C"), 0.0);
  EXPECT_DOUBLE_EQ(laws.number(100, "temperature_C"), 60.0);
  for (std::size_t i = 0; i < laws.rows.size(); ++i) {
    const double t = laws.number(i, "temperature_C");
    EXPECT_NEAR(laws.number(i, "log10_aT_wlf"), wlf_log10_aT(t), 0.2) << "T = " << t;
    EXPECT_TRUE(std::isfinite(laws.number(i, "log10_aT_arrhenius"))) << "T = " << t;
  }
  EXPECT_NEAR(laws.number(50, "log10_aT_wlf"), 0.0, 1e-12);  // row 50 is 30 C = T_ref
  const Table mc = read_csv(out / "master_curve.csv");
  EXPECT_EQ(mc.header, (std::vector<std::string>{"temperature_C", "x", "y", "y2", "x_reduced",
                                                 "y_reduced", "y2_reduced"}));
  ASSERT_EQ(mc.rows.size(), 7u * 17u);
  // Reduced data lie on the master curve: G'(x_reduced) within the 1 % noise (5 sd).
  for (std::size_t i = 0; i < mc.rows.size(); ++i) {
    EXPECT_NEAR(std::log(mc.number(i, "y_reduced") / maxwell_storage(mc.number(i, "x_reduced"))),
                0.0, 0.08);
  }
  expect_no_nan(out);
}

TEST_F(FlowCli, MastercurveWithAReferenceBetweenStatesShiftsRelativeToIt) {
  auto args = tts_files(dir_, {0, 10, 20, 30, 40, 50, 60});
  const fs::path out = dir_ / "mc";
  args.insert(args.begin(), "mastercurve");
  append(args, {std::string("--x"), std::string("Angular frequency"), std::string("--y"),
                std::string("Storage modulus"), std::string("--y2"), std::string("Loss modulus"),
                std::string("--tref"), std::string("35"), std::string("--out"), out.string()});
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const Table shifts = read_csv(out / "shifts.csv");
  ASSERT_EQ(shifts.rows.size(), 7u);
  // The offset at 35 C comes from a law fitted through the states (an Arrhenius line in 1/T),
  // which is not the WLF truth: differences between states are exact to the fit, the common
  // offset is good to the law's misfit, ~0.02 decades over 10 K here; allow 0.05 plus 4 stderr.
  for (std::size_t i = 0; i < shifts.rows.size(); ++i) {
    const double t = shifts.number(i, "temperature_C");
    const double truth = wlf_log10_aT(t) - wlf_log10_aT(35.0);
    EXPECT_LT(std::abs(shifts.number(i, "log10_aT") - truth),
              0.05 + 4.0 * shifts.number(i, "log10_aT_stderr"))
        << "T = " << t;
    EXPECT_GT(shifts.number(i, "log10_aT_stderr"), 0.0);  // no state sits at T_ref
  }
  const json s = read_json(out / "summary.json");
  EXPECT_NE(s["reference"]["method"].get<std::string>().find("between"), std::string::npos);
}

TEST_F(FlowCli, PhysicsMastercurveMeasuresTheEta0ErrorAsAVerticalShift) {
  // Suspension sweeps whose eta0(T) is the Arrhenius truth, analysed with a constant --eta0 =
  // eta0(25 C): eta/eta0_assumed = eta_r eta0(T)/eta0(25), so log10 bT = log10(eta0(T)/eta0(25)).
  const Arrhenius eta0;
  const WyartCates wc;
  std::mt19937_64 rng(13);
  std::vector<std::string> args = {"mastercurve"};
  for (double t : {10.0, 25.0, 40.0}) {
    const fs::path p = dir_ / ("susp_" + std::to_string(static_cast<int>(t)) + "C.csv");
    write_flow_file(p, t, wc_points(wc, eta0(t), rng));
    args.push_back(p.string());
  }
  const fs::path out = dir_ / "phys";
  append(args, {std::string("--physics"), std::string("--eta0"), std::to_string(eta0(25.0)),
                std::string("--vertical"), std::string("--no-horizontal"), std::string("--tref"),
                std::string("25"), std::string("--out"), out.string()});
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const Table shifts = read_csv(out / "shifts.csv");
  ASSERT_EQ(shifts.rows.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const double t = shifts.number(i, "temperature_C");
    const double truth = std::log10(eta0(t) / eta0(25.0));
    if (t == 25.0) continue;
    EXPECT_LT(std::abs(shifts.number(i, "log10_bT") - truth),
              4.0 * shifts.number(i, "log10_bT_stderr"))
        << "T = " << t;
    EXPECT_EQ(shifts.number(i, "log10_aT"), 0.0);
  }
  const json s = read_json(out / "summary.json");
  EXPECT_EQ(s["mode"], "physics");
  // Unshifted, the wrong eta0 spoils the physics-driven collapse; shifted, it is within noise.
  EXPECT_GT(s["collapse"]["physics"]["S"].get<double>(), 10.0);
  EXPECT_LT(s["collapse"]["after"][0]["S"].get<double>(), 3.0);
  const Table mc = read_csv(out / "master_curve.csv");
  EXPECT_EQ(mc.header,
            (std::vector<std::string>{"temperature_C", "stress_Pa", "eta_r", "eta_r_stderr",
                                      "stress_reduced_Pa", "eta_r_reduced", "flags"}));
  EXPECT_EQ(mc.rows.size(), 90u);
  expect_no_nan(out);
}

TEST_F(FlowCli, PhysicsMastercurveWithTheRightSolventModelCollapsesWithoutShifts) {
  const Arrhenius eta0;
  const WyartCates wc;
  const json solvent = {{"schema", "shearrev.eta0.v1"},
                        {"model", "arrhenius"},
                        {"parameters",
                         {{"Ea_over_R_K", {{"value", eta0.Ea_over_R_K}, {"unit", "K"}}},
                          {"eta_ref_Pa_s", {{"value", eta0.eta_ref_Pa_s}, {"unit", "Pa s"}}},
                          {"T_ref_C", {{"value", eta0.T_ref_C}, {"unit", "C"}}}}}};
  write_text(dir_ / "solvent.json", solvent.dump());
  std::mt19937_64 rng(17);
  std::vector<std::string> args = {"mastercurve"};
  for (double t : {10.0, 25.0, 40.0}) {
    const fs::path p = dir_ / ("susp_" + std::to_string(static_cast<int>(t)) + "C.csv");
    write_flow_file(p, t, wc_points(wc, eta0(t), rng));
    args.push_back(p.string());
  }
  const fs::path out = dir_ / "phys";
  append(args, {std::string("--physics"), std::string("--solvent"),
                (dir_ / "solvent.json").string(), std::string("--no-horizontal"),
                std::string("--tref"), std::string("25"), std::string("--out"), out.string()});
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = read_json(out / "summary.json");
  // S ~ 1 for a collapse within the noise (docs/physics.md 4.4b); 2 % noise estimated from the
  // data.
  EXPECT_LT(s["collapse"]["physics"]["S"].get<double>(), 3.0);
  const Table shifts = read_csv(out / "shifts.csv");
  ASSERT_EQ(shifts.rows.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(shifts.number(i, "log10_aT"), 0.0);
  expect_no_nan(out);
}

// --- the shared real files ------------------------------------------------------------------

TEST_F(FlowCli, RealTriosTtsFileGivesAMasterCurveOfGPrimeAndGDoublePrime) {
  const fs::path file =
      testing::shared_formats_dir() / "trios" / "hermes_ARESG2_freqsweep_TTS_150to-40C_LIMS.txt";
  SHEARREV_REQUIRE_SHARED_FILE(file);
  for (const char* tref : {"30", "35"}) {  // a measured state, then between 30 and 40 C
    const fs::path out = dir_ / (std::string("mc_") + tref);
    const auto r = run_shearrev({"mastercurve", file.string(), "--x", "Angular frequency", "--y",
                                 "Storage modulus", "--y2", "Loss modulus", "--drop-nonpositive",
                                 "--tref", tref, "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
    // One G'' point at -40 C is negative in the file: left out with a warning, not fitted.
    EXPECT_NE(r.stderr_text.find("1 of 17 points"), std::string::npos) << r.stderr_text;
    const Table shifts = read_csv(out / "shifts.csv");
    ASSERT_EQ(shifts.rows.size(), 20u);
    // Time-temperature superposition: aT falls monotonically with T (above T_ref aT < 1).
    for (std::size_t i = 0; i < shifts.rows.size(); ++i) {
      const double t = shifts.number(i, "temperature_C");
      const double a = shifts.number(i, "log10_aT");
      ASSERT_TRUE(std::isfinite(a)) << "T = " << t;
      if (t > std::stod(tref) + 5.0) {
        EXPECT_LT(a, 0.0) << "T = " << t;
      }
      if (t < std::stod(tref) - 5.0) {
        EXPECT_GT(a, 0.0) << "T = " << t;
      }
    }
    const json s = read_json(out / "summary.json");
    EXPECT_LT(s["collapse"]["after"][0]["S"].get<double>(),
              s["collapse"]["before"][0]["S"].get<double>());
    std::cout << "TRIOS tref " << tref << ": WLF C1 " << s["wlf"]["C1"] << " +- "
              << s["wlf"]["C1_stderr"] << ", C2 " << s["wlf"]["C2_K"] << " K, S after "
              << s["collapse"]["after"][0]["S"] << " (before " << s["collapse"]["before"][0]["S"]
              << ")\n";
    expect_no_nan(out);
  }
}

TEST_F(FlowCli, RealRheoCompassOilGivesAnEta0FitWithFlaggedLowRatePoints) {
  const fs::path file =
      testing::shared_formats_dir() / "antonpaar" / "rheocompass_12T_viscosity_curves_cp1252.txt";
  SHEARREV_REQUIRE_SHARED_FILE(file);
  const fs::path out = dir_ / "oil";
  const auto r =
      run_shearrev({"eta0", file.string(), "--model", "arrhenius", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("below torque resolution"), std::string::npos);
  EXPECT_NE(r.stderr_text.find("stress <= 0"), std::string::npos);
  // 12 tests, one with no name and so no temperature: skipped with a warning naming it.
  EXPECT_NE(r.stderr_text.find("block 'Steady State Viscosity Curve' has no temperature"),
            std::string::npos)
      << r.stderr_text;
  const Table csv = read_csv(out / "eta0.csv");
  ASSERT_EQ(csv.rows.size(), 11u);
  double used = 0.0;
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    used += csv.number(i, "n_points");
    EXPECT_LE(csv.number(i, "n_points"), 25.0);
    EXPECT_GT(csv.number(i, "eta0_Pa_s"), 1e-3);  // an oil of ~10-100 mPa s
    EXPECT_LT(csv.number(i, "eta0_Pa_s"), 1.0);
  }
  EXPECT_LT(used, 11.0 * 25.0 - 50.0);         // flagged points (79 here) are not fitted
  EXPECT_EQ(csv.number(0, "n_points"), 16.0);  // 80 C: 9 below 0.1 uN m (3 of them negative)
  const json s = read_json(out / "summary.json");
  const double ea = s["parameters"]["Ea_over_R_K"]["value"].get<double>();
  EXPECT_GT(ea, 500.0);  // viscosity falls with temperature
  std::cout << "RheoCompass oil: Ea/R " << ea << " +- " << s["parameters"]["Ea_over_R_K"]["stderr"]
            << " K, eta_ref " << s["parameters"]["eta_ref_Pa_s"]["value"] << " Pa s at "
            << s["T_ref_C"] << " C, rms ln residual " << s["rms_ln_residual"] << "\n";
  expect_no_nan(out);
}

// --- eta0 plateau robust to a torque offset; the eta0(T) stderr propagated into eta_r --------

TEST_F(FlowCli, Eta0OffsetPlateauRemovesATorqueOffsetBiasThatTheMedianKeeps) {
  // Solvent files with a constant +0.09 uN m torque offset (as on the RheoCompass oil file): the
  // median of eta = eta0 + offset/rate over the usable points is high by ~4-5 % here; the
  // default offset plateau is not, and reports the offset in summary.json.
  const Arrhenius truth;
  std::mt19937_64 rng(23);
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<std::string> files;
  for (double t : {10.0, 30.0, 50.0}) {
    std::vector<Point> pts;
    for (int i = 0; i < 21; ++i) {
      const double rate = 1e-3 * std::pow(10.0, 5.0 * i / 20.0);
      const double torque =
          truth(t) * rate * (1.0 + 0.005 * z(rng)) / kStressPerTorque + 2e-9 * z(rng) + 9e-8;
      pts.push_back({rate, torque * kStressPerTorque, torque * kStressPerTorque / rate, torque});
    }
    const fs::path p = dir_ / ("offset_" + std::to_string(static_cast<int>(t)) + "C.csv");
    write_flow_file(p, t, pts);
    files.push_back(p.string());
  }
  std::map<std::string, Table> plateaus;
  for (const char* method : {"median", "offset"}) {
    std::vector<std::string> args = {"eta0"};
    args.insert(args.end(), files.begin(), files.end());
    const fs::path out = dir_ / method;
    append(args, {"--model", "arrhenius", "--plateau", method, "--out", out.string()});
    const auto r = run_shearrev(args);
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
    plateaus[method] = read_csv(out / "eta0.csv");
    const json s = read_json(out / "summary.json");
    EXPECT_EQ(s["plateau"], method);
    for (const auto& st : s["states"]) {
      if (std::string(method) == "offset") {
        // ~15 % of it (a few nN m of noise on 90 nN m, ~4 stderr).
        ASSERT_TRUE(st["torque_offset_N_m"].is_number()) << st;
        EXPECT_NEAR(st["torque_offset_N_m"].get<double>(), 9e-8, 1.5e-8) << st;
        EXPECT_TRUE(st["offset_Pa_stderr"].is_number());
      } else {
        EXPECT_TRUE(st["offset_Pa"].is_null());
      }
    }
    expect_no_nan(out);
  }
  for (std::size_t i = 0; i < 3; ++i) {
    const double t = plateaus["offset"].number(i, "temperature_C");
    // Offset fit: within 4 of its stderr; the median: > 2.5 % high (measured 3.8-5 %).
    EXPECT_LT(std::abs(plateaus["offset"].number(i, "eta0_Pa_s") - truth(t)),
              4.0 * plateaus["offset"].number(i, "eta0_Pa_s_stderr"))
        << "T = " << t;
    EXPECT_GT(plateaus["median"].number(i, "eta0_Pa_s") / truth(t), 1.025) << "T = " << t;
  }
}

TEST_F(FlowCli, OnsetPropagatesTheSolventCovarianceIntoEtaRStderr) {
  // A solvent model with a known covariance: at T the relative eta0 stderr is, by hand,
  // sqrt((se_ref/eta_ref)^2 + u^2 se_E^2 + 2 u cov(E, eta_ref)/eta_ref), u = 1/T - 1/T_ref.
  // The data file has no point stderr, so eta_r_stderr = eta_r times that (to the CSV's 10
  // significant digits).
  const Arrhenius eta0;
  const double se_e = 80.0, se_ref = 0.003, cov = -0.4 * se_e * se_ref;
  const json solvent = {
      {"schema", "shearrev.eta0.v1"},
      {"model", "arrhenius"},
      {"parameters",
       {{"Ea_over_R_K", {{"value", eta0.Ea_over_R_K}, {"stderr", se_e}, {"unit", "K"}}},
        {"eta_ref_Pa_s", {{"value", eta0.eta_ref_Pa_s}, {"stderr", se_ref}, {"unit", "Pa s"}}},
        {"T_ref_C", {{"value", eta0.T_ref_C}, {"unit", "C"}}}}},
      {"covariance",
       {{"names", {"Ea_over_R_K", "eta_ref_Pa_s"}},
        {"matrix", {{se_e * se_e, cov}, {cov, se_ref * se_ref}}}}}};
  write_text(dir_ / "solvent.json", solvent.dump());
  const WyartCates wc;
  std::mt19937_64 rng(29);
  const double t = 15.0;
  const fs::path file = dir_ / "susp_15C.csv";
  write_flow_file(file, t, wc_points(wc, eta0(t), rng));
  const double u = 1.0 / (t + kC2K) - 1.0 / (eta0.T_ref_C + kC2K);
  const double r = se_ref / eta0.eta_ref_Pa_s;
  const double hand = std::sqrt(r * r + u * u * se_e * se_e + 2.0 * u * cov / eta0.eta_ref_Pa_s);

  const fs::path out = dir_ / "onset";
  auto res = run_shearrev({"onset", file.string(), "--solvent", (dir_ / "solvent.json").string(),
                           "--phi", "0.5", "--out", out.string()});
  ASSERT_EQ(res.exit_code, 0) << res.stderr_text;
  const Table fc = read_csv(out / "fit_curve.csv");
  ASSERT_EQ(fc.rows.size(), 30u);
  for (std::size_t i = 0; i < fc.rows.size(); ++i) {
    EXPECT_NEAR(fc.number(i, "eta_r_stderr") / fc.number(i, "eta_r"), hand, 1e-8 * hand) << i;
  }
  const json s = read_json(out / "summary.json");
  EXPECT_NEAR(s["states"][0]["eta0_relative_stderr"].get<double>(), hand, 1e-12);
  EXPECT_NE(s["states"][0]["eta0_uncertainty"]["method"].get<std::string>().find("covariance"),
            std::string::npos);

  // --eta0 with --eta0-stderr: the relative stderr is their ratio.
  const fs::path out2 = dir_ / "onset2";
  res = run_shearrev({"onset", file.string(), "--eta0", "0.2", "--eta0-stderr", "0.01", "--phi",
                      "0.5", "--out", out2.string()});
  ASSERT_EQ(res.exit_code, 0) << res.stderr_text;
  const Table fc2 = read_csv(out2 / "fit_curve.csv");
  for (std::size_t i = 0; i < fc2.rows.size(); ++i) {
    EXPECT_NEAR(fc2.number(i, "eta_r_stderr") / fc2.number(i, "eta_r"), 0.05, 1e-9) << i;
  }
  EXPECT_EQ(read_json(out2 / "summary.json")["states"][0]["eta0_uncertainty"]["method"],
            "--eta0-stderr / --eta0");
  expect_no_nan(out);
  expect_no_nan(out2);
}

TEST_F(FlowCli, Eta0SummaryCarriesTheCovarianceThatMastercurveSolventPropagates) {
  const Arrhenius truth;
  auto args = solvent_files({10, 25, 40}, truth, 31);
  args.insert(args.begin(), "eta0");
  const fs::path out = dir_ / "eta0";
  append(args, {"--model", "arrhenius", "--tref", "25", "--out", out.string()});
  ASSERT_EQ(run_shearrev(args).exit_code, 0);
  const json s = read_json(out / "summary.json");
  ASSERT_TRUE(s["covariance"].is_object()) << s;
  EXPECT_EQ(s["covariance"]["names"], (json{"Ea_over_R_K", "eta_ref_Pa_s"}));
  const json& m = s["covariance"]["matrix"];
  ASSERT_EQ(m.size(), 2u);
  const double se_e = s["parameters"]["Ea_over_R_K"]["stderr"].get<double>();
  const double se_ref = s["parameters"]["eta_ref_Pa_s"]["stderr"].get<double>();
  EXPECT_NEAR(m[0][0].get<double>(), se_e * se_e, 1e-9 * se_e * se_e);
  EXPECT_NEAR(m[1][1].get<double>(), se_ref * se_ref, 1e-9 * se_ref * se_ref);
  EXPECT_DOUBLE_EQ(m[0][1].get<double>(), m[1][0].get<double>());

  // Physics master curve through that model: at T_ref = 25 C the relative eta0 stderr is the
  // prefactor's alone, se_ref / eta_ref (u = 0); eta_r_stderr = eta_r times it there.
  const WyartCates wc;
  std::mt19937_64 rng(37);
  std::vector<std::string> mc = {"mastercurve"};
  for (double t : {10.0, 25.0, 40.0}) {
    const fs::path p = dir_ / ("susp_" + std::to_string(static_cast<int>(t)) + "C.csv");
    write_flow_file(p, t, wc_points(wc, truth(t), rng));
    mc.push_back(p.string());
  }
  const fs::path mc_out = dir_ / "phys";
  append(mc, {"--physics", "--solvent", (out / "summary.json").string(), "--no-horizontal",
              "--tref", "25", "--out", mc_out.string()});
  const auto r = run_shearrev(mc);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const double eta_ref = s["parameters"]["eta_ref_Pa_s"]["value"].get<double>();
  const Table curve = read_csv(mc_out / "master_curve.csv");
  std::size_t at_ref = 0;
  for (std::size_t i = 0; i < curve.rows.size(); ++i) {
    ASSERT_TRUE(std::isfinite(curve.number(i, "eta_r_stderr"))) << i;
    if (curve.number(i, "temperature_C") != 25.0) continue;
    ++at_ref;
    EXPECT_NEAR(curve.number(i, "eta_r_stderr") / curve.number(i, "eta_r"), se_ref / eta_ref,
                1e-8 * se_ref / eta_ref);
  }
  EXPECT_EQ(at_ref, 30u);
  const json ms = read_json(mc_out / "summary.json");
  EXPECT_NE(ms["states"][1]["eta0_uncertainty"]["method"].get<std::string>().find("covariance"),
            std::string::npos);
  expect_no_nan(mc_out);
}

TEST_F(FlowCli, OnsetWithPhiAboveThePhiMOfTheDataStaysFiniteAndSaysSo) {
  // The data jam at ~11 Pa (phi = 0.60 > phi_m = 0.58) and stop at 8 Pa; `--phi 0.6` forces a
  // fit with phi_m > phi. A clear result: exit 0, no NaN in any output, a warning naming phi_m.
  WyartCates wc;
  wc.phi = 0.60;
  std::mt19937_64 rng(41);
  const fs::path file = dir_ / "jam_20C.csv";
  write_flow_file(file, 20.0, wc_points(wc, 1.0, rng, 0.1, 8.0, 30));
  const fs::path out = dir_ / "jam";
  const auto r =
      run_shearrev({"onset", file.string(), "--eta0", "1", "--phi", "0.6", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("phi_m"), std::string::npos) << r.stderr_text;
  const json s = read_json(out / "summary.json");
  EXPECT_GT(s["states"][0]["wyart_cates"]["parameters"]["phi_m"]["value"].get<double>(), 0.6);
  expect_no_nan(out);
}

}  // namespace
}  // namespace shearrev
