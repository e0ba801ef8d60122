// The simulate summary.json (lib/results/simulation_run): its keys as lab scripts read them
// (a hand-written file in the contract's layout), the round trip, and one-line errors.
#include "results/simulation_run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "test_paths.hpp"

namespace shearrev::results {
namespace {

using nlohmann::json;

SimulationSummary example() {
  SimulationSummary s;
  sim::SteadyStateResult st;
  st.shear_rate = 0.74;
  st.stress_reduced = 1.25;
  st.eta_r = 80.5;
  st.eta_r_stderr = std::nan("");  // written as null
  st.eta_hydro_source = 10.0;
  st.eta_contact_dashpot = 2.5;
  st.kn = 5e4;
  st.samples = 41;
  s.steady.push_back(st);
  sim::ReversalDirect d;
  d.by_type.hydro_after = 12.0;
  d.by_type.contact_dashpot_after = 1.5;
  d.by_source.contact_before = 70.0;
  d.by_type_all_lubrication = d.by_type;
  d.by_type_dashpots_as_contact.contact_before = 80.0;
  d.by_type_dashpots_as_contact.contact_dashpot_before = 3.0;
  d.reversals = 6;
  s.direct = d;
  s.readoff = SimReadoff{.eta_H = 13.3, .eta_H_stderr = 1.2, .n_reversals = 6};
  s.readoff->warnings = {"a warning"};
  s.run.wall_s = 12.5;
  s.run.diagnostics.steps = 12345;
  s.run.diagnostics.seconds_solve = 3.5;
  s.run.n_particles = 250;
  s.run.kn = 5e4;
  s.run.resumed = true;
  s.virtual_daq = VirtualDaqRecord{.eta0_Pa_s = 1.78,
                                   .radius_m = 0.7e-6,
                                   .critical_load_N = 0.5e-12,
                                   .rate_unit_per_s = 100.0,
                                   .stress_unit_Pa = 1.0};
  s.warnings = {"w1"};
  s.provenance.tool = "shearrev 0.0";
  s.provenance.seed = 7;
  s.provenance.options = {{"shear_rate", 0.74}, {"n_particles", 250}};
  return s;
}

TEST(SimulationSummary, WritesTheKeysLabScriptsRead) {
  const json j = simulation_summary_json(example());
  EXPECT_EQ(j["schema"], "shearrev.simulation.v1");
  EXPECT_EQ(j["steady"][0]["eta_r"], 80.5);
  EXPECT_TRUE(j["steady"][0]["eta_r_stderr"].is_null());
  EXPECT_EQ(j["steady"][0]["by_source"]["eta_hydro"], 10.0);
  EXPECT_EQ(j["steady"][0]["samples"], 41);
  const json& direct = j["reversal"]["direct"];
  EXPECT_EQ(direct["eta_hydro_after"], 12.0);
  EXPECT_EQ(direct["eta_contact_dashpot_after"], 1.5);
  EXPECT_EQ(direct["by_source"]["eta_contact_before"], 70.0);
  EXPECT_FALSE(direct["by_source"].contains("eta_contact_dashpot_before"));
  EXPECT_EQ(direct["by_type_dashpots_as_contact"]["eta_contact_dashpot_before"], 3.0);
  EXPECT_EQ(direct["reversals"], 6);
  EXPECT_EQ(j["reversal"]["readoff"]["eta_H"], 13.3);
  EXPECT_EQ(j["reversal"]["readoff"]["warnings"][0], "a warning");
  EXPECT_EQ(j["run"]["steps"], 12345);
  EXPECT_EQ(j["run"]["cpu_seconds"]["solve"], 3.5);
  EXPECT_EQ(j["run"]["min_strain_step"], 0.0);
  EXPECT_EQ(j["run"]["resumed"], true);
  EXPECT_EQ(j["virtual_daq"]["path"], "virtual_daq.csv");
  EXPECT_EQ(j["virtual_daq"]["rate_unit_per_s"], 100.0);
  EXPECT_EQ(j["provenance"]["options"]["shear_rate"], 0.74);
  EXPECT_EQ(j["provenance"]["seed"], 7);
}

TEST(SimulationSummary, ReadsBackWhatItWroteKeyForKey) {
  const json j = simulation_summary_json(example());
  auto back = parse_simulation_summary(j, "summary.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(simulation_summary_json(*back).dump(), j.dump());
  EXPECT_TRUE(std::isnan(back->steady[0].eta_r_stderr));
  EXPECT_EQ(back->steady[0].eta_hydro_source, 10.0);
  EXPECT_EQ(back->shear_rate_reduced(), 0.74);
  ASSERT_TRUE(back->readoff.has_value());
  EXPECT_EQ(back->readoff->n_reversals, 6U);
}

TEST(SimulationSummary, ReadsAHandWrittenFileAndLeavesMissingKeysAtTheirDefaults) {
  // As an earlier v1 simulate wrote it: no kn, no dashpots, a failed read-off, no "run".
  const json j = json::parse(R"({
    "schema": "shearrev.simulation.v1",
    "steady": [{"shear_rate": 0.1, "stress_reduced": 0.5, "eta_r": 60.0, "eta_r_stderr": null,
                "by_source": {"eta_contact": 40.0}}],
    "reversal": {"direct": {"eta_hydro_after": 11.0, "reversals": 3,
                            "by_source": {"eta_hydro_after": 9.0}},
                 "readoff": null, "readoff_error": "too few legs"},
    "virtual_daq": {"eta0_Pa_s": 0.98, "radius_m": 1e-6, "rate_unit_per_s": 2.0},
    "warnings": [],
    "provenance": {"options": {"shear_rate": 0.1}}})");
  auto s = parse_simulation_summary(j, "old/summary.json");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->steady.size(), 1U);
  EXPECT_EQ(s->steady[0].eta_contact_source, 40.0);
  EXPECT_EQ(s->steady[0].kn, 0.0);
  ASSERT_TRUE(s->direct.has_value());
  // Before issue 13 the top grouping counted the dashpots as contact, and this file has no
  // all-lubrication grouping at all.
  EXPECT_EQ(s->direct->by_type_dashpots_as_contact.hydro_after, 11.0);
  EXPECT_FALSE(s->all_lubrication_known);
  EXPECT_EQ(s->direct->by_source.hydro_after, 9.0);
  EXPECT_EQ(s->direct->reversals, 3);
  EXPECT_FALSE(s->readoff.has_value());
  EXPECT_EQ(s->readoff_error, "too few legs");
  EXPECT_EQ(s->virtual_daq.rate_unit_per_s, 2.0);
  EXPECT_EQ(s->shear_rate_reduced(), 0.1);
}

TEST(SimulationSummary, ReadsThePreIssue13GroupingsIntoTheCurrentOnes) {
  const json j = json::parse(R"({
    "schema": "shearrev.simulation.v1", "steady": [],
    "reversal": {"direct": {"eta_hydro_after": 9.0, "eta_contact_before": 80.0,
                            "eta_contact_dashpot_before": 3.0, "reversals": 2,
                            "by_type_all_lubrication": {"eta_hydro_after": 12.0,
                                                        "eta_contact_before": 77.0}},
                 "readoff": {"eta_H": 13.0}}})");
  auto s = parse_simulation_summary(j, "old/summary.json");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_TRUE(s->direct.has_value());
  EXPECT_TRUE(s->all_lubrication_known);
  EXPECT_EQ(s->direct->by_type.hydro_after, 12.0);
  EXPECT_EQ(s->direct->by_type.contact_before, 77.0);
  EXPECT_EQ(s->direct->by_type.contact_dashpot_before, 3.0);
  EXPECT_EQ(s->direct->by_type_dashpots_as_contact.hydro_after, 9.0);
  EXPECT_EQ(s->direct->by_type_dashpots_as_contact.contact_before, 80.0);
  // Written back in the current layout, it reads back the same.
  auto again = parse_simulation_summary(simulation_summary_json(*s), "again.json");
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(again->direct->by_type.hydro_after, 12.0);
  EXPECT_EQ(again->direct->by_type_dashpots_as_contact.hydro_after, 9.0);
}

TEST(SimulationSummary, AWrongTypeOrSchemaIsAOneLineErrorNamingTheFileAndKey) {
  json j = simulation_summary_json(example());
  j["run"]["cpu_seconds"]["solve"] = "fast\nvery";
  auto s = parse_simulation_summary(j, "runs/a/summary.json");
  ASSERT_FALSE(s);
  const std::string m = s.error().message;
  EXPECT_NE(m.find("runs/a/summary.json: run.cpu_seconds.solve"), std::string::npos) << m;
  EXPECT_NE(m.find("expected a number or null"), std::string::npos) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  j = simulation_summary_json(example());
  j["steady"][0]["samples"] = -3;
  s = parse_simulation_summary(j, "x.json");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("steady[0].samples"), std::string::npos) << s.error().message;
  j = simulation_summary_json(example());
  j["schema"] = "shearrev.sweep.v1";
  s = parse_simulation_summary(j, "x.json");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("expected 'shearrev.simulation.v1'"), std::string::npos);
  auto missing = read_simulation_summary("/nonexistent/summary.json");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent/summary.json"), std::string::npos);
}

TEST(SimulationSummary, ReadsTheBundledSimulateOutputsOfEarlierVersions) {
  // The report's fixtures were written by simulate before this reader existed.
  const auto dir = shearrev::testing::fixtures_dir() / "report";
  for (const char* run : {"simulation_rate_0.5", "simulation_rate_2", "sweep/runs/shear_rate=3"}) {
    auto s = read_simulation_summary(dir / run / "summary.json");
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_FALSE(s->steady.empty() && !s->direct) << run;
    EXPECT_GT(s->virtual_daq.eta0_Pa_s, 0.0) << run;
    EXPECT_GT(s->shear_rate_reduced(), 0.0) << run;
  }
}

}  // namespace
}  // namespace shearrev::results
