// Issue 4 section 6 (and the stability cases of section 5) for `eta0`, `mastercurve` and
// `onset`: every bad input gives exit code 1, exactly one line `shearrev: error: ...` naming the
// file and the place, and no file in the output directory.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using testing::run_shearrev;

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// Exit code 1, one stderr line starting "shearrev: error:" holding every needle, nothing in
/// `out_dir` (absent, or without any regular file).
void expect_clean_failure(const testing::RunResult& r, const std::vector<std::string>& needles,
                          const fs::path& out_dir) {
  EXPECT_EQ(r.exit_code, 1) << r.stderr_text;
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1u) << r.stderr_text;
  EXPECT_EQ(lines[0].rfind("shearrev: error: ", 0), 0u) << lines[0];
  for (const auto& n : needles) {
    EXPECT_NE(lines[0].find(n), std::string::npos) << "missing '" << n << "' in: " << lines[0];
  }
  if (fs::exists(out_dir)) {
    for (const auto& e : fs::recursive_directory_iterator(out_dir)) {
      EXPECT_FALSE(e.is_regular_file()) << "output left behind: " << e.path();
    }
  }
}

/// A Newtonian flow curve at `t_C`: eta0 Pa s at rates 0.1-100 1/s, torque 1e-5..1e-2 N m.
std::string newtonian_csv(double t_C, double eta0 = 0.1, const std::string& visc_unit = "Pa s") {
  std::string s = "shear rate [1/s],shear stress [Pa],viscosity [" + visc_unit +
                  "],torque [N m],temperature [C]\n";
  const double scale = visc_unit == "mPa s" ? 1e3 : 1.0;
  for (int i = 0; i < 10; ++i) {
    const double rate = 0.1 * std::pow(10.0, 3.0 * i / 9.0);
    const double stress = eta0 * rate;
    s += std::to_string(rate) + "," + std::to_string(stress) + "," + std::to_string(eta0 * scale) +
         "," + std::to_string(stress / 2.445e5 * 1e3) + "," + std::to_string(t_C) + "\n";
  }
  return s;
}

class FlowBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    out_ = dir_ / "out";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name, const std::string& text) {
    write_text(dir_ / name, text);
    return (dir_ / name).string();
  }
  fs::path dir_, out_;
};

TEST_F(FlowBadInput, AnUnknownUnitNamesTheFileTheChannelAndTheUnit) {
  const auto a = file("a.csv", newtonian_csv(20.0, 0.1, "furlong"));
  const auto b = file("b.csv", newtonian_csv(40.0));
  expect_clean_failure(run_shearrev({"eta0", a, b, "--model", "arrhenius", "--out", out_.string()}),
                       {"a.csv", "viscosity", "furlong"}, out_);
}

TEST_F(FlowBadInput, AColumnNotInTheFileListsTheColumnsThatAre) {
  const auto a = file("a.csv", newtonian_csv(20.0));
  const auto b = file("b.csv", newtonian_csv(40.0));
  expect_clean_failure(run_shearrev({"mastercurve", a, b, "--x", "Angular frequency", "--y",
                                     "viscosity", "--tref", "20", "--out", out_.string()}),
                       {"a.csv", "Angular frequency", "shear rate", "torque"}, out_);
  expect_clean_failure(run_shearrev({"eta0", a, b, "--model", "arrhenius", "--stress", "tau",
                                     "--out", out_.string()}),
                       {"a.csv", "'tau'", "shear stress"}, out_);
}

TEST_F(FlowBadInput, AFileWithNoUsableStateIsNamed) {
  // No temperature anywhere (no column, no metadata, nothing in the name).
  const auto none = file("plain.csv", "shear rate [1/s],shear stress [Pa]\n1,0.1\n2,0.2\n");
  expect_clean_failure(run_shearrev({"eta0", none, "--model", "arrhenius", "--out", out_.string()}),
                       {"plain.csv", "temperature"}, out_);
  // No stress or rate channel at all.
  const auto cols = file("cols.csv", "time [s],force [N]\n0,1\n1,2\n");
  expect_clean_failure(run_shearrev({"onset", cols, "--eta0", "1", "--out", out_.string()}),
                       {"cols.csv", "stress"}, out_);
}

TEST_F(FlowBadInput, NonPositiveValuesHandedToALogFitAreAnErrorNamingTheSample) {
  // Issue 12: by default such points are left out with a warning; --strict makes them the
  // error this test checks.
  const auto a = file("a.csv", newtonian_csv(20.0));
  std::string bad = newtonian_csv(40.0);
  bad.replace(bad.rfind(",0.1"), 4, ",-0.1");  // last row: viscosity -0.1 Pa s
  const auto b = file("b.csv", bad);
  expect_clean_failure(
      run_shearrev({"mastercurve", a, b, "--x", "shear rate", "--y", "viscosity", "--vertical",
                    "--no-horizontal", "--strict", "--tref", "20", "--out", out_.string()}),
      {"b.csv", "viscosity", "sample 9", "-0.1"}, out_);
}

TEST_F(FlowBadInput, AllPointsFlaggedIsAnErrorNamingTheCurve) {
  // Every torque below the resolution.
  const auto a = file("a.csv", newtonian_csv(20.0));
  const auto b = file("b.csv", newtonian_csv(40.0));
  expect_clean_failure(run_shearrev({"eta0", a, b, "--model", "arrhenius", "--torque-resolution",
                                     "1", "--out", out_.string()}),
                       {"a.csv", "flagged", "below torque resolution"}, out_);
  // Every eta_C of a rates.csv negative.
  std::string rates =
      "input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,eta_H,"
      "eta_H_stderr,eta_C,eta_C_stderr\n";
  for (int i = 1; i <= 8; ++i) {
    rates +=
        "r" + std::to_string(i) + ".csv,25,1," + std::to_string(i) + ",4,10,0.1,11,0.1,-1,0.1\n";
  }
  const auto r = file("rates.csv", rates);
  expect_clean_failure(run_shearrev({"onset", r, "--component", "C", "--out", out_.string()}),
                       {"rates.csv", "all 8 points flagged"}, out_);
}

TEST_F(FlowBadInput, AVolumeFractionOutsideTheModelsDomainIsRefusedBeforeFitting) {
  const auto a = file("a.csv", newtonian_csv(20.0));
  for (const char* phi : {"1.0", "0", "1.3"}) {
    expect_clean_failure(
        run_shearrev({"onset", a, "--eta0", "0.1", "--phi", phi, "--out", out_.string()}),
        {"--phi", "(0, 1)"}, out_);
  }
}

TEST_F(FlowBadInput, ASingleStateCannotMakeAMasterCurve) {
  // Two files at the same temperature merge into one state.
  const auto a = file("a.csv", newtonian_csv(20.0));
  const auto b = file("b.csv", newtonian_csv(20.2));
  expect_clean_failure(run_shearrev({"mastercurve", a, b, "--x", "shear rate", "--y", "viscosity",
                                     "--tref", "20", "--out", out_.string()}),
                       {"1 state", "a.csv", "at least 2"}, out_);
}

TEST_F(FlowBadInput, AnOutputPathThatCannotBeADirectoryIsNamedBeforeAnyWork) {
  const auto a = file("a.csv", newtonian_csv(20.0));
  const auto b = file("b.csv", newtonian_csv(40.0));
  write_text(dir_ / "blocker", "a file where a directory should be");
  const fs::path out = dir_ / "blocker" / "out";
  expect_clean_failure(run_shearrev({"eta0", a, b, "--model", "arrhenius", "--out", out.string()}),
                       {"blocker", "not a directory"}, out);
  expect_clean_failure(run_shearrev({"mastercurve", a, b, "--x", "shear rate", "--y", "viscosity",
                                     "--vertical", "--tref", "20", "--out", out.string()}),
                       {"blocker"}, out);
  expect_clean_failure(run_shearrev({"onset", a, "--eta0", "0.1", "--out", out.string()}),
                       {"blocker"}, out);
}

TEST_F(FlowBadInput, BadModelsAndSolventFilesAreNamed) {
  const auto a = file("a.csv", newtonian_csv(20.0));
  const auto b = file("b.csv", newtonian_csv(40.0));
  expect_clean_failure(run_shearrev({"eta0", a, b, "--model", "andrade", "--out", out_.string()}),
                       {"--model", "andrade"}, out_);
  const auto solvent = file("solvent.json", R"({"model": "arrhenius", "parameters": {}})");
  expect_clean_failure(run_shearrev({"onset", a, "--solvent", solvent, "--out", out_.string()}),
                       {"solvent.json", "eta_ref_Pa_s"}, out_);
  expect_clean_failure(run_shearrev({"onset", a, "--out", out_.string()}),
                       {"a.csv", "--eta0", "--solvent"}, out_);
}

TEST_F(FlowBadInput, ABrokenRatesFileNamesTheLineAndColumn) {
  const auto r = file(
      "rates.csv",
      "input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,eta_H,"
      "eta_H_stderr,eta_C,eta_C_stderr\nrun1.csv,25,1,2,4,thirty,0.1,10,0.1,20,0.1\n");
  expect_clean_failure(run_shearrev({"onset", r, "--out", out_.string()}),
                       {"rates.csv:2", "eta_inf", "thirty"}, out_);
}

TEST_F(FlowBadInput, CurvesThatCannotOverlapAreAClearErrorNotANaN) {
  // Two Newtonian states whose rate ranges do not overlap: horizontal shifting of a flat curve
  // has no overlap to work with.
  std::string hi = "shear rate [1/s],viscosity [Pa s],temperature [C]\n";
  std::string lo = hi;
  for (int i = 0; i < 6; ++i) {
    lo += std::to_string(0.01 * (i + 1)) + ",0.1,20\n";
    hi += std::to_string(100.0 * (i + 1)) + ",0.05,40\n";
  }
  const auto a = file("lo.csv", lo);
  const auto b = file("hi.csv", hi);
  expect_clean_failure(run_shearrev({"mastercurve", a, b, "--x", "shear rate", "--y", "viscosity",
                                     "--tref", "20", "--out", out_.string()}),
                       {"lo.csv", "hi.csv"}, out_);
}

TEST_F(FlowBadInput, BadPlateauEta0StderrAndCovarianceOptionsAreOneLineErrors) {
  const auto a = file("a.csv", newtonian_csv(20.0));
  const auto b = file("b.csv", newtonian_csv(40.0));
  expect_clean_failure(run_shearrev({"eta0", a, b, "--model", "arrhenius", "--plateau", "mode",
                                     "--out", out_.string()}),
                       {"--plateau", "'mode'", "median, mean or offset"}, out_);
  expect_clean_failure(
      run_shearrev({"onset", a, "--eta0", "0.1", "--eta0-stderr", "-1", "--out", out_.string()}),
      {"--eta0-stderr", "-1"}, out_);
  // A solvent model whose covariance names a parameter it does not have.
  const auto solvent =
      file("solvent.json", R"({"model": "arrhenius", "parameters": {)"
                           R"("Ea_over_R_K": {"value": 3000}, "eta_ref_Pa_s": {"value": 0.1},)"
                           R"("T_ref_C": {"value": 30}}, "covariance": {"names": ["B_K"],)"
                           R"("matrix": [[1]]}})");
  expect_clean_failure(run_shearrev({"onset", a, "--solvent", solvent, "--out", out_.string()}),
                       {"solvent.json", "covariance.names[0]", "B_K"}, out_);
}

}  // namespace
}  // namespace shearrev
