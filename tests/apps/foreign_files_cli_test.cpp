// End to end (issue 12): the shapes of other labs' and programs' files through `info`,
// `convert` and the flow commands - RepTate .osc/.tts/.shear with short fixed-width rows, wide
// X,Y tables of digitised curves with --temperatures / --block-temperature and --x X --y Y,
// LF_DEM whitespace data - and the flow commands' handling of non-positive points (left out
// by default with one warning per state naming the count and channel, --strict an error,
// listed in summary.json). Every input is written here.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;
using testing::read_text_file;
using testing::run_shearrev;

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

class ForeignFilesCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(std::string("foreign_") +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

/// A RepTate .osc sweep at `t_C` (the shape of RepTate's PI_LINEAR files: 14 names, 11
/// right-aligned values per row, a Latin-1 units row with a blank unit): G', G'' of one
/// Maxwell mode with relaxation time tau shifted by aT, i.e. G(w aT).
std::string osc_file(double t_C, double log10_aT) {
  std::string s = "T=" + std::to_string(t_C) + ";Mw=225.9;chem=PI;\n";
  s += "Freq\tG'\tG\"\tTemp\tStrain\tPhaseAngle\tEta*\tTorque\tPhaseAngle\tEta\"\tEta'\tTemp\t"
       "tan_delta\tNormalStress\n";
  s += "rad/s\tPa\tPa\t\xB0"
       "C\t%\t\xB0\tPa-s\tN-m\t\xB0\tPa-s\tPa-s\t\xB0"
       "C\t \tPa\n";
  const double g0 = 1e5, tau = 1.0, a = std::pow(10.0, log10_aT);
  char cell[32];
  for (int i = 0; i < 12; ++i) {
    const double w = 100.0 * std::pow(10.0, -i / 3.0);
    const double wt = w * a * tau;
    const double gp = g0 * wt * wt / (1 + wt * wt), gpp = g0 * wt / (1 + wt * wt);
    const double values[11] = {w, gp, gpp, t_C, 0.5, 45.0, 1e4, 1e-3, 45.0, 1e4, 1e4};
    for (double v : values) {
      std::snprintf(cell, sizeof cell, "%15.6g", v);
      s += cell;
    }
    s += "\n";
  }
  return s;
}

TEST_F(ForeignFilesCli, InfoConvertAndMastercurveReadRepTateOscFiles) {
  const fs::path a = dir_ / "PI_-10C.osc", b = dir_ / "PI_10C.osc", c = dir_ / "PI_30C.tts";
  write_text(a, osc_file(-10, 1.0));
  write_text(b, osc_file(10, 0.0));
  write_text(c, osc_file(30, -0.8));
  const auto info = run_shearrev({"info", "--json", a.string()});
  ASSERT_EQ(info.exit_code, 0) << info.stderr_text;
  const json doc = json::parse(info.stdout_text);
  EXPECT_EQ(doc["format"], "reptate");
  ASSERT_EQ(doc["blocks"][0]["channels"].size(), 14U);
  EXPECT_EQ(doc["blocks"][0]["properties"]["missing_trailing_columns"], "3");
  EXPECT_EQ(doc["blocks"][0]["channels"][3]["unit"], "degC");
  EXPECT_TRUE(doc["blocks"][0]["channels"][13]["first"][0].is_null());  // NaN, written as null

  // convert: the three columns without a value are left out of CSV, with a warning each.
  const fs::path csv = dir_ / "PI_-10C.csv";
  const auto conv = run_shearrev({"convert", a.string(), csv.string()});
  ASSERT_EQ(conv.exit_code, 0) << conv.stderr_text;
  EXPECT_THAT(conv.stderr_text, HasSubstr("channel 'tan_delta' holds no value"));
  const auto back = run_shearrev({"info", "--json", csv.string()});
  ASSERT_EQ(back.exit_code, 0) << back.stderr_text;
  EXPECT_EQ(json::parse(back.stdout_text)["blocks"][0]["channels"].size(), 11U);

  // mastercurve: the shifts of the three states (log10 aT = 1, 0, -0.8 relative to 10 C).
  const fs::path out = dir_ / "mc";
  const auto mc = run_shearrev({"mastercurve", a.string(), b.string(), c.string(), "--x", "Freq",
                                "--y", "G'", "--y2", "G\"", "--tref", "10", "--out", out.string()});
  ASSERT_EQ(mc.exit_code, 0) << mc.stderr_text;
  const json s = json::parse(read_text_file(out / "summary.json"));
  ASSERT_EQ(s["states"].size(), 3U);
  const double expected[] = {1.0, 0.0, -0.8};
  for (std::size_t k = 0; k < 3; ++k) {
    // Exact Maxwell data (6 significant digits): the shift to a few 1e-3 decade.
    EXPECT_NEAR(s["states"][k]["log10_aT"].get<double>(), expected[k], 0.01) << s["states"][k];
  }
}

TEST_F(ForeignFilesCli, Eta0ReadsRepTateShearFilesThroughRateAndViscosityNames) {
  std::vector<std::string> args = {"eta0"};
  for (double t : {20.0, 40.0, 60.0}) {
    const double eta = 0.1 * std::exp(3000.0 * (1.0 / (t + 273.15) - 1.0 / 313.15));
    std::string s = "T=" + std::to_string(t) + ";phi=0;\ngdot      eta\n";
    for (int i = 0; i < 8; ++i) {
      const double rate = std::pow(10.0, i / 2.0);
      char line[64];
      std::snprintf(line, sizeof line, "%-10.6g%.6g\n", rate, eta);
      s += line;
    }
    const fs::path p = dir_ / ("oil_" + std::to_string(static_cast<int>(t)) + "C.shear");
    write_text(p, s);
    args.push_back(p.string());
  }
  const fs::path out = dir_ / "eta0";
  args.insert(args.end(), {"--rate", "gdot", "--viscosity", "eta", "--model", "arrhenius", "--out",
                           out.string()});
  const auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_THAT(r.stderr_text, HasSubstr("no stress channel; stress = 'eta' x 'gdot'"));
  const json s = json::parse(read_text_file(out / "summary.json"));
  // Exact viscosities (6 digits): E_a/R to 0.1 %.
  EXPECT_NEAR(s["parameters"]["Ea_over_R_K"]["value"].get<double>(), 3000.0, 3.0);

  // onset on a RepTate .shear suspension curve (Wyart-Cates, phi 0.5, phi_0 0.64, phi_m 0.58,
  // sigma* 10 Pa, eta0 0.1 Pa s; exact to 6 digits): sigma* to 1 %.
  std::string susp = "T=25;phi=0.5;\ngdot      eta\n";
  for (int i = 0; i < 30; ++i) {
    const double sigma = 0.1 * std::pow(1e4, i / 29.0);
    const double f = -std::expm1(-sigma / 10.0);
    const double g = 1.0 - 0.5 / (f * 0.58 + (1.0 - f) * 0.64);
    const double eta = 0.1 / (g * g);
    char line[64];
    std::snprintf(line, sizeof line, "%-14.6g%.6g\n", sigma / eta, eta);
    susp += line;
  }
  const fs::path shear = dir_ / "susp_25C.shear";
  write_text(shear, susp);
  const fs::path onset_out = dir_ / "onset";
  const auto o = run_shearrev({"onset", shear.string(), "--rate", "gdot", "--viscosity", "eta",
                               "--eta0", "0.1", "--phi", "0.5", "--out", onset_out.string()});
  ASSERT_EQ(o.exit_code, 0) << o.stderr_text;
  const json os = json::parse(read_text_file(onset_out / "summary.json"));
  EXPECT_NEAR(os["states"][0]["wyart_cates"]["parameters"]["sigma_star_Pa"]["value"].get<double>(),
              10.0, 0.1);
}

// --- wide X,Y tables of digitised curves -------------------------------------------------------

/// A WebPlotDigitizer export of G'(w) at three states named `n1,n2,n3`, shifted by 1, 0, -1
/// decades, ragged (the last state has two points fewer) and with trailing commas.
std::string digitised(const std::string& n1, const std::string& n2, const std::string& n3) {
  std::string s = n1 + ",," + n2 + ",," + n3 + ",,\nX,Y,X,Y,X,Y,\n";
  const double shifts[] = {1.0, 0.0, -1.0};
  for (int i = 0; i < 10; ++i) {
    const double w = std::pow(10.0, -1.0 + i * 0.3);
    for (int k = 0; k < 3; ++k) {
      if (k == 2 && i >= 8) {
        s += ",,";
        continue;
      }
      const double wt = w * std::pow(10.0, shifts[k]);
      char pair[64];
      std::snprintf(pair, sizeof pair, "%.8g,%.8g,", w, 1e4 * wt * wt / (1 + wt * wt));
      s += pair;
    }
    s += "\n";
  }
  return s;
}

TEST_F(ForeignFilesCli, MastercurveShiftsAWideXYTableWithTemperaturesFromTheNames) {
  const fs::path file = dir_ / "digitised.csv";
  write_text(file, digitised("97C", "100.6 \u00b0C", "T=110"));
  const fs::path out = dir_ / "mc";
  const auto r = run_shearrev({"mastercurve", file.string(), "--x", "X", "--y", "Y", "--tref",
                               "100.6", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = json::parse(read_text_file(out / "summary.json"));
  ASSERT_EQ(s["states"].size(), 3U);
  EXPECT_DOUBLE_EQ(s["states"][0]["temperature_C"].get<double>(), 97.0);
  EXPECT_DOUBLE_EQ(s["states"][2]["temperature_C"].get<double>(), 110.0);
  EXPECT_NEAR(s["states"][0]["log10_aT"].get<double>(), 1.0, 0.01);
  EXPECT_NEAR(s["states"][2]["log10_aT"].get<double>(), -1.0, 0.01);
}

TEST_F(ForeignFilesCli, TemperaturesOptionsNameBlocksWhoseNamesCarryNone) {
  const fs::path file = dir_ / "phi.csv";
  write_text(file, digitised("0.68", "0.70", "0.72"));
  const fs::path out = dir_ / "mc";
  // Without temperatures no state has one.
  auto r = run_shearrev({"mastercurve", file.string(), "--x", "X", "--y", "Y", "--tref", "20",
                         "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("no block with a temperature"));
  // In block order.
  r = run_shearrev({"mastercurve", file.string(), "--x", "X", "--y", "Y", "--temperatures",
                    "10,20,30", "--tref", "20", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  json s = json::parse(read_text_file(out / "summary.json"));
  EXPECT_DOUBLE_EQ(s["states"][2]["temperature_C"].get<double>(), 30.0);
  EXPECT_NEAR(s["states"][0]["log10_aT"].get<double>(), 1.0, 0.01);
  // By name (overriding one of the list's values).
  r = run_shearrev({"mastercurve", file.string(), "--x", "X", "--y", "Y", "--temperatures",
                    "10,20,30", "--block-temperature", "0.72=40", "--tref", "20", "--out",
                    out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  s = json::parse(read_text_file(out / "summary.json"));
  EXPECT_DOUBLE_EQ(s["states"][2]["temperature_C"].get<double>(), 40.0);
  // A count that does not match, and a name that is not there: one line each.
  r = run_shearrev({"mastercurve", file.string(), "--x", "X", "--y", "Y", "--temperatures", "10,20",
                    "--tref", "20", "--out", (dir_ / "bad").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_THAT(r.stderr_text, HasSubstr("--temperatures gives 2 temperatures but the inputs have 3 "
                                       "blocks ('0.68'"));
  r = run_shearrev({"mastercurve", file.string(), "--x", "X", "--y", "Y", "--block-temperature",
                    "0.99=10", "--tref", "20", "--out", (dir_ / "bad").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("no block is named '0.99'; the blocks are: '0.68'"));
  EXPECT_FALSE(fs::exists(dir_ / "bad" / "summary.json"));
}

TEST_F(ForeignFilesCli, Eta0ReadsDigitisedViscosityCurvesWithBlockTemperatures) {
  // eta(gammadot) of an oil digitised at three temperatures: X = rate, Y = viscosity.
  std::string s = "a,,b,,c,,\nX,Y,X,Y,X,Y\n";
  const double temps[] = {20.0, 40.0, 60.0};
  for (int i = 0; i < 6; ++i) {
    for (double t : temps) {
      const double eta = 0.1 * std::exp(3000.0 * (1.0 / (t + 273.15) - 1.0 / 313.15));
      char pair[64];
      std::snprintf(pair, sizeof pair, "%.6g,%.6g,", std::pow(10.0, i * 0.4), eta);
      s += pair;
    }
    s += "\n";
  }
  const fs::path file = dir_ / "literature.csv";
  write_text(file, s);
  const fs::path out = dir_ / "eta0";
  const auto r =
      run_shearrev({"eta0", file.string(), "--rate", "X", "--viscosity", "Y", "--block-temperature",
                    "a=20", "--block-temperature", "b=40", "--block-temperature", "c=60", "--model",
                    "arrhenius", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json sum = json::parse(read_text_file(out / "summary.json"));
  EXPECT_NEAR(sum["parameters"]["Ea_over_R_K"]["value"].get<double>(), 3000.0, 3.0);
  EXPECT_EQ(sum["provenance"]["options"]["block_temperatures"].size(), 3U);
}

// --- LF_DEM data through info -------------------------------------------------------------------

TEST_F(ForeignFilesCli, InfoListsTheColumnsOfAnLfDemDataFile) {
  const fs::path file = dir_ / "data_D3N500VF0.51.dat";
  write_text(file,
             "# LF_DEM version v2.0\n# np 500\n# data in hydro units.\n#1: time \n#2: shear strain "
             "\n#3: shear rate \n#4: viscosity \n0 0 1 57.9 \n0.01 0.01 1 58.1 \n0.02 0.02 1 "
             "58.4 \n");
  const auto r = run_shearrev({"info", "--json", file.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json doc = json::parse(r.stdout_text);
  const json& channels = doc["blocks"][0]["channels"];
  ASSERT_EQ(channels.size(), 4U);
  EXPECT_EQ(channels[1]["name"], "shear strain");
  EXPECT_EQ(channels[3]["first"], json::array({57.9, 58.1, 58.4}));
  EXPECT_NEAR(channels[3]["dt_s"].get<double>(), 0.01, 1e-12);  // an evenly spaced time column
  EXPECT_EQ(doc["properties"]["layout"], "whitespace columns");
}

TEST_F(ForeignFilesCli, InfoOnAFileNoLayoutFitsNamesTheLineAndTheLayoutsTried) {
  const fs::path file = dir_ / "odd.txt";
  write_text(file, "x y z\n1 2 3\n4 5 6 7\n");
  const auto r = run_shearrev({"info", "--json", file.string()});
  EXPECT_EQ(r.exit_code, 1);
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1U) << r.stderr_text;
  EXPECT_THAT(lines[0], HasSubstr("odd.txt:3: row has 4 fields"));
  EXPECT_THAT(lines[0], HasSubstr("layouts tried: wide X,Y pairs"));
  EXPECT_THAT(lines[0], HasSubstr("whitespace columns (chosen: 3 columns"));
  // An instrument export recognised from its content names that layout.
  const fs::path osc = dir_ / "cut.osc";
  write_text(osc, "T=25;\nw\tG'\tG''\n1 2 3\n4 x 6\n");
  const auto r2 = run_shearrev({"info", "--json", osc.string()});
  EXPECT_EQ(r2.exit_code, 1);
  ASSERT_EQ(r2.stderr_lines().size(), 1U) << r2.stderr_text;
  EXPECT_THAT(r2.stderr_text, HasSubstr("cut.osc:4: column 2 ('G'')"));
  EXPECT_THAT(r2.stderr_text, HasSubstr("layouts tried: RepTate text"));
}

// --- non-positive points in log-log work ------------------------------------------------------

/// Two G'(w), G''(w) states as a CSV pair; state 0 has a negative G'' at point 3 (as the
/// TRIOS TTS file has one at -40 C).
void write_sweeps(const fs::path& dir) {
  for (int k = 0; k < 2; ++k) {
    std::string s = "# temperature_C: " + std::to_string(20 + 20 * k) +
                    "\nAngular frequency [rad/s],Storage modulus [Pa],Loss modulus [Pa]\n";
    for (int i = 0; i < 12; ++i) {
      const double w = std::pow(10.0, -1.0 + i * 0.25) * (k == 0 ? 10.0 : 1.0);
      const double gp = 1e4 * w * w / (1 + w * w), gpp = 1e4 * w / (1 + w * w);
      char line[96];
      std::snprintf(line, sizeof line, "%.8g,%.8g,%.8g\n", std::pow(10.0, -1.0 + i * 0.25), gp,
                    (k == 0 && i == 3) ? -29868376.0 : gpp);
      s += line;
    }
    write_text(dir / ("sweep_" + std::to_string(k) + ".csv"), s);
  }
}

TEST_F(ForeignFilesCli, MastercurveLeavesOutANegativeModulusByDefaultAndStrictRefusesIt) {
  write_sweeps(dir_);
  const std::vector<std::string> base = {"mastercurve",
                                         (dir_ / "sweep_0.csv").string(),
                                         (dir_ / "sweep_1.csv").string(),
                                         "--x",
                                         "Angular frequency",
                                         "--y",
                                         "Storage modulus",
                                         "--y2",
                                         "Loss modulus",
                                         "--tref",
                                         "40"};
  auto args = base;
  args.insert(args.end(), {"--out", (dir_ / "mc").string()});
  auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  // One warning for the state: how many, which channel.
  EXPECT_THAT(r.stderr_text, HasSubstr("1 of 12 points left out of the log-log fit"));
  EXPECT_THAT(r.stderr_text, HasSubstr("'Loss modulus' at 1"));
  const json s = json::parse(read_text_file(dir_ / "mc" / "summary.json"));
  const json& left = s["states"][0]["left_out"];
  ASSERT_EQ(left.size(), 1U) << s["states"][0];
  EXPECT_EQ(left[0]["channel"], "Loss modulus");
  EXPECT_EQ(left[0]["points"], json::array({3}));
  EXPECT_TRUE(s["states"][1]["left_out"].empty());
  EXPECT_NEAR(s["states"][0]["log10_aT"].get<double>(), 1.0, 0.01);
  // --drop-nonpositive is still accepted and changes nothing.
  args = base;
  args.insert(args.end(), {"--drop-nonpositive", "--out", (dir_ / "mc2").string()});
  r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_EQ(read_text_file(dir_ / "mc2" / "shifts.csv"),
            read_text_file(dir_ / "mc" / "shifts.csv"));
  // --strict: one line naming the channel and the sample, nothing written.
  args = base;
  args.insert(args.end(), {"--strict", "--out", (dir_ / "strict").string()});
  r = run_shearrev(args);
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_THAT(r.stderr_text, HasSubstr("channel 'Loss modulus' sample 3 is -29868376"));
  EXPECT_FALSE(fs::exists(dir_ / "strict" / "summary.json"));
}

/// A Newtonian solvent file at `t_C` whose two lowest-rate points have a negative stress (and
/// viscosity), as below-offset readings do.
void write_solvent(const fs::path& path, double t_C) {
  const double eta = 0.1 * std::exp(3000.0 * (1.0 / (t_C + 273.15) - 1.0 / 313.15));
  std::string s = "shear rate [1/s],shear stress [Pa],viscosity [Pa s],temperature [C]\n";
  for (int i = 0; i < 12; ++i) {
    const double rate = std::pow(10.0, -1.0 + i * 0.3);
    const double stress = i < 2 ? -0.01 : eta * rate;
    char line[128];
    std::snprintf(line, sizeof line, "%.8g,%.8g,%.8g,%.2f\n", rate, stress, stress / rate, t_C);
    s += line;
  }
  write_text(path, s);
}

TEST_F(ForeignFilesCli, Eta0AndOnsetLeaveOutNonPositivePointsListThemAndStrictRefusesThem) {
  std::vector<std::string> files;
  for (double t : {20.0, 40.0, 60.0}) {
    files.push_back((dir_ / ("solvent_" + std::to_string(static_cast<int>(t)) + ".csv")).string());
    write_solvent(files.back(), t);
  }
  std::vector<std::string> args = {"eta0"};
  args.insert(args.end(), files.begin(), files.end());
  args.insert(args.end(), {"--model", "arrhenius", "--out", (dir_ / "eta0").string()});
  auto r = run_shearrev(args);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  // One line per state naming the count and the channels.
  EXPECT_THAT(r.stderr_text,
              HasSubstr("2 of 12 points left out (a log-log fit needs values > 0): stress <= 0 in "
                        "2 ('shear stress'), viscosity <= 0 in 2 ('viscosity')"));
  const json s = json::parse(read_text_file(dir_ / "eta0" / "summary.json"));
  const json& np = s["states"][0]["non_positive"];
  ASSERT_EQ(np.size(), 2U) << np;
  EXPECT_EQ(np[0]["quantity"], "stress");
  EXPECT_EQ(np[0]["channel"], "shear stress");
  EXPECT_EQ(np[0]["points"], json::array({0, 1}));
  EXPECT_NEAR(s["parameters"]["Ea_over_R_K"]["value"].get<double>(), 3000.0, 3.0);
  ASSERT_EQ(s["states"][0]["plateau_rate_range_1_per_s"].size(), 2U);

  args.back() = (dir_ / "strict").string();
  args.push_back("--strict");
  r = run_shearrev(args);
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_THAT(r.stderr_text,
              HasSubstr("--strict makes non-positive or non-finite points an error"));
  EXPECT_FALSE(fs::exists(dir_ / "strict" / "summary.json"));

  // onset: a Wyart-Cates suspension (phi 0.5, phi_0 0.64, phi_m 0.58, sigma* 10 Pa) whose two
  // lowest-stress points read negative.
  std::string susp = "shear rate [1/s],shear stress [Pa],viscosity [Pa s],temperature [C]\n";
  for (int i = 0; i < 30; ++i) {
    const double sigma = 0.1 * std::pow(1e4, i / 29.0);
    const double f = -std::expm1(-sigma / 10.0);
    const double g = 1.0 - 0.5 / (f * 0.58 + (1.0 - f) * 0.64);
    const double eta = 0.1 / (g * g);
    const double stress = i < 2 ? -sigma : sigma;
    char line[128];
    std::snprintf(line, sizeof line, "%.8g,%.8g,%.8g,25\n", sigma / eta, stress,
                  stress / (sigma / eta));
    susp += line;
  }
  write_text(dir_ / "susp.csv", susp);
  std::vector<std::string> onset = {
      "onset", (dir_ / "susp.csv").string(), "--eta0", "0.1", "--phi", "0.5",
      "--out", (dir_ / "onset").string()};
  r = run_shearrev(onset);
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json o = json::parse(read_text_file(dir_ / "onset" / "summary.json"));
  EXPECT_EQ(o["states"][0]["non_positive"][0]["points"], json::array({0, 1}));
  onset.back() = (dir_ / "onset_strict").string();
  onset.push_back("--strict");
  r = run_shearrev(onset);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("stress <= 0 in 2"));
}

// --- the real TRIOS TTS file with the new default ----------------------------------------------

TEST_F(ForeignFilesCli, RealTriosTtsFileNoLongerStopsOnItsNegativeLossModulus) {
  const fs::path file =
      testing::shared_formats_dir() / "trios" / "hermes_ARESG2_freqsweep_TTS_150to-40C_LIMS.txt";
  SHEARREV_REQUIRE_SHARED_FILE(file);
  const fs::path out = dir_ / "tts";
  const auto r = run_shearrev({"mastercurve", file.string(), "--x", "Angular frequency", "--y",
                               "Storage modulus", "--y2", "Loss modulus", "--tref", "30", "--out",
                               out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_THAT(r.stderr_text, HasSubstr("1 of 17 points left out of the log-log fit"));
  EXPECT_THAT(r.stderr_text, HasSubstr("'Loss modulus' at 1"));
  const json s = json::parse(read_text_file(out / "summary.json"));
  ASSERT_EQ(s["states"].size(), 20U);
  std::size_t listed = 0;
  for (const auto& st : s["states"]) {
    for (const auto& e : st["left_out"]) {
      EXPECT_EQ(e["channel"], "Loss modulus");
      EXPECT_EQ(e["points"], json::array({16}));  // sample 16 (0-based) of the -40 C step
      ++listed;
    }
  }
  EXPECT_EQ(listed, 1U);
}

}  // namespace
}  // namespace shearrev
