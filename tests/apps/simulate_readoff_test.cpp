// The seed's central validation (Lin et al. 2015, Fig. 3(c)) as a checked property, end to end
// through `shearrev simulate`: at one reversal point the read-off of the virtual DAQ trace
// (lib/reversal, summary.json reversal.readoff) equals the parts the simulator splits directly
// (reversal.direct, by force type: hydrodynamic = every rate-proportional resistance, the
// touching pairs' dashpots included; contact = the springs); and the virtual DAQ file read by
// `shearrev reversal` like an experiment's gives the simulator's own read-off. Plus the new
// keys' bad values and the packing warning. One simulation for the suite (N = 60, phi = 0.51,
// CLM, 0.74 gammadot0, 6 reversals, legs of 1.5 strain: ~53 CPU-s in the dev build at the
// default kn = 5e4, ~20 at 1e4).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using shearrev::testing::read_text_file;
using testing::run_shearrev;

double num(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

// One test, one simulation (ctest runs every test in its own process, so a suite fixture would
// simulate once per test).
TEST(SimulateReadOff, MatchesTheDirectSplitAndTheReversalCommandAtOneReversalPoint) {
  const fs::path dir = testing::scratch_dir("simulate_readoff");
  std::ofstream(dir / "run.toml") << "[simulation]\n"
                                     "n_particles = 60\nphi = 0.51\nseed = 3\n"
                                     "friction = \"clm\"\nprotocol = \"reversal\"\n"
                                     "shear_rate = 0.74\nstrain = 1.5\nreversals = 6\n"
                                     "equilibration_strain = 1.0\noutput_interval = 0.05\n";
  auto r = run_shearrev(
      {"simulate", (dir / "run.toml").string(), "--out", (dir / "sim").string(), "--no-progress"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json summary = json::parse(read_text_file(dir / "sim" / "summary.json"));
  const json& ro = summary["reversal"]["readoff"];
  const json& d = summary["reversal"]["direct"];
  ASSERT_TRUE(ro.is_object()) << summary.dump(2);

  // eta_H against the direct parts after the reversal (default grouping). The read-off's window
  // mean is of the whole stress, so eta_H is hydro after + springs after + repulsion after: the
  // simulator's own strain-trapezoid means of its per-part samples over the same window
  // (lib/sim/protocol.cpp), an independent path from the read-off's apex, measured-rate
  // normalisation and exact window edges. Measured (this run, default kn = 5e4): 13.49707269868
  // both, 1.5e-14 apart; the bound 1e-6 fails on any window or normalisation slip (the old
  // window end alone moved eta_H by 0.6-1.0 %). The springs' part is the contacts the reversed
  // flow builds inside the window (data/sim/README.md): 1.41 here, 10.4 % of eta_H, so eta_H
  // is 11.6 % above hydro after, within the 25 %. The other bound, 2 combined
  // standard errors, is not asserted: with the honest errors of the reversals' spread
  // (eta_H 13.50 +- 0.62, hydro after 12.09 +- 0.24) the springs' part is 2.1 of them here and
  // 14 at N = 250 with 48 reversals; it passed before only with the noise-model errors (1.49
  // combined), 3-8x too large on a simulated trace. That criterion is open on issue 13.
  const double eta_h = num(ro, "eta_H");
  const double hydro = num(d, "eta_hydro_after");
  const double springs = num(d, "eta_contact_after");
  const double h_err = std::hypot(num(ro, "eta_H_stderr"), num(d, "eta_hydro_after_stderr"));
  RecordProperty("eta_H", std::to_string(eta_h));
  RecordProperty("hydro_after", std::to_string(hydro));
  RecordProperty("eta_H_combined_stderr", std::to_string(h_err));
  RecordProperty("contact_after", std::to_string(springs));
  EXPECT_NEAR(eta_h, hydro + springs + num(d, "eta_repulsion_after"), 1e-6 * eta_h);
  EXPECT_LT(std::abs(eta_h - hydro), 0.25 * hydro) << eta_h << " vs " << hydro;
  // The springs are a minority of the window's stress (10.4 % measured; a network that did
  // not unload at the reversal would give eta_H near eta_inf, 62.7 here).
  EXPECT_LT(springs, 0.2 * eta_h) << springs << " of " << eta_h;
  EXPECT_GT(num(d, "eta_contact_before"), hydro);  // the thickened state

  // eta_C is the direct contact part before the reversal, eta_inf the whole stress there.
  // Measured: eta_C 49.62 vs contact before 70.25 (combined 25.5, the read-off's part the
  // reversals' spread; at kn = 1e4: 80.78 vs 74.04, combined 14.2).
  const double eta_c = num(ro, "eta_C");
  const double contact = num(d, "eta_contact_before");
  const double c_err = std::hypot(num(ro, "eta_C_stderr"), num(d, "eta_contact_before_stderr"));
  RecordProperty("eta_C", std::to_string(eta_c));
  RecordProperty("contact_before", std::to_string(contact));
  RecordProperty("eta_C_combined_stderr", std::to_string(c_err));
  EXPECT_LT(std::abs(eta_c - contact), 2.0 * c_err) << eta_c << " vs " << contact;
  const double eta_inf = num(ro, "eta_inf");
  const double before = num(d, "eta_r_before");
  EXPECT_LT(std::abs(eta_inf - before),
            2.0 * std::hypot(num(ro, "eta_inf_stderr"), num(d, "eta_r_before_stderr")))
      << eta_inf << " vs " << before;

  // The virtual DAQ file read by `shearrev reversal` like an experiment's (a direct
  // stress/strain file: calibration/direct_stress_strain.toml, eta0 and the imposed rate from
  // summary.json's virtual_daq) gives the simulator's own read-off: the bound 1 %.
  // Measured: equal to 1e-14 relative (the file holds the trace at 17 digits, the simulator
  // calibrates it with the same direct profile, and the command's per-cycle offset model, equal
  // and opposite in the 3 + and 3 - legs, cancels from the means). At 12 digits eta_H moved by
  // 2.2 %: this test caught that.
  const json& vd = summary["virtual_daq"];
  const fs::path out = dir / "readoff";
  r = run_shearrev({"reversal", (dir / "sim" / "virtual_daq.csv").string(), "--profile",
                    (testing::source_dir() / "calibration" / "direct_stress_strain.toml").string(),
                    "--eta0", std::to_string(num(vd, "eta0_Pa_s")), "--rate",
                    std::to_string(0.74 * num(vd, "rate_unit_per_s")), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json cli = json::parse(read_text_file(out / "virtual_daq" / "summary.json"))["summary"];
  for (const char* k : {"eta_H", "eta_inf"}) {
    RecordProperty(std::string("cli_") + k, std::to_string(num(cli, k)));
    EXPECT_NEAR(num(cli, k), num(ro, k), 0.01 * std::abs(num(ro, k))) << k;
  }
  EXPECT_EQ(cli["n_reversals"], ro["n_reversals"]);

  // Every grouping under its own key; dashpots as contact moves the dashpot part from
  // hydrodynamic to contact.
  for (const char* k : {"eta_hydro_before", "eta_contact_before", "eta_hydro_after",
                        "eta_contact_after", "eta_hydro_after_stderr", "eta_contact_before_stderr",
                        "eta_r_before", "eta_contact_dashpot_before", "eta_contact_dashpot_after",
                        "by_source", "by_type_all_lubrication", "by_type_dashpots_as_contact"}) {
    EXPECT_TRUE(d.contains(k)) << k;
  }
  const json& c = d["by_type_dashpots_as_contact"];
  EXPECT_NEAR(num(c, "eta_hydro_after") + num(d, "eta_contact_dashpot_after"),
              num(d, "eta_hydro_after"), 1e-9 * std::abs(num(d, "eta_hydro_after")));
  EXPECT_NEAR(num(c, "eta_contact_before") - num(d, "eta_contact_dashpot_before"),
              num(d, "eta_contact_before"), 1e-9 * std::abs(num(d, "eta_contact_before")));
  const json& opts = summary["provenance"]["options"];
  EXPECT_EQ(opts["window_samples"], 32);
  EXPECT_EQ(opts["dashpot"], "lubrication");
  fs::remove_all(dir);
}

TEST(SimulateBadInput, NamesTheKeyAndTheExpectedValuesOfTheNewOptions) {
  const fs::path dir = testing::scratch_dir("simulate_bad_keys");
  std::ofstream(dir / "run.toml") << "[simulation]\nn_particles = 20\nphi = 0.4\n";
  for (const auto& [set, expected] :
       {std::pair{"dashpot=bogus", "\"lubrication\" or \"lfdem\""},
        std::pair{"lubrication_stress=bogus", "\"virial\" or \"stresslet\""},
        std::pair{"tangential_springs=bogus", "\"implicit\" or \"explicit\""},
        std::pair{"contact_relaxation_time=0", "contact_relaxation_time = 0 is outside"},
        std::pair{"window_samples=1", "window_samples = 1 is outside [2, 1000]"}}) {
    auto r = run_shearrev({"simulate", (dir / "run.toml").string(), "--out", (dir / "out").string(),
                           "--set", set, "--no-progress"});
    EXPECT_EQ(r.exit_code, 1) << set;
    ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
    EXPECT_NE(r.stderr_text.find(expected), std::string::npos) << r.stderr_text;
    EXPECT_NE(r.stderr_text.find("run.toml"), std::string::npos) << r.stderr_text;
    EXPECT_FALSE(fs::exists(dir / "out" / "summary.json")) << set;
  }
  fs::remove_all(dir);
}

TEST(SimulatePacking, ThatCannotBeRelaxedIsAWarningNamingTheOverlap) {
  const fs::path dir = testing::scratch_dir("simulate_packing");
  std::ofstream(dir / "run.toml") << "[simulation]\nn_particles = 100\nphi = 0.66\n"
                                     "friction = \"none\"\nstrain = 0.002\n"
                                     "equilibration_strain = 0.0\noutput_interval = 0.001\n";
  auto r = run_shearrev(
      {"simulate", (dir / "run.toml").string(), "--out", (dir / "out").string(), "--no-progress"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("did not relax"), std::string::npos) << r.stderr_text;
  const json s = json::parse(read_text_file(dir / "out" / "summary.json"));
  ASSERT_FALSE(s["warnings"].empty());
  EXPECT_NE(s["warnings"][0].get<std::string>().find("largest overlap"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace shearrev
