// The outputs of `shearrev mastercurve` (lib/results/master_curve): the key set of summary.json
// as the command has written it, the write -> read round trip of both modes, and one-line
// errors naming the file and the key.
#include "results/master_curve.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "core/atomic_file.hpp"
#include "key_paths.hpp"
#include "test_paths.hpp"

namespace shearrev::results {
namespace {

using nlohmann::json;
using testing::header;

MasterCurveRun example(bool physics) {
  MasterCurveRun run;
  MasterCurveSummary& s = run.summary;
  s.physics = physics;
  s.tref_C = 30.0;
  s.x = "Angular frequency";
  s.y = "Storage modulus";
  s.y2 = "Loss modulus";
  s.wlf = {.valid = true,
           .C1 = 8.9,
           .C1_stderr = 0.2,
           .C2_K = 101.6,
           .C2_K_stderr = 3.0,
           .T_ref_C = 30.0,
           .rms_residual = 0.01,
           .note = ""};
  s.arrhenius = {.valid = true,
                 .Ea_over_R_K = 9000.0,
                 .Ea_over_R_K_stderr = 50.0,
                 .T_ref_C = 30.0,
                 .rms_residual = 0.02,
                 .note = "curved"};
  s.quality_before = {{.S = 120.0, .n_points_compared = 40, .n_curves_compared = 3}};
  s.quality_after = {{.S = 1.1, .n_points_compared = 38, .n_curves_compared = 3}};
  if (physics) {
    s.physics_quality =
        flow::CollapseQuality{.S = 2.0, .n_points_compared = 30, .n_curves_compared = 3};
    s.physics_log10_noise = 0.01;
  }
  s.anchor_state = 1;
  s.reference_method = "T_ref 30 C is the measured state 'b'";
  for (int k = 0; k < 3; ++k) {
    MasterCurveState st;
    st.shift = {.label = std::string(1, static_cast<char>('a' + k)),
                .temperature_C = 10.0 + 20.0 * k,
                .log10_aT = 1.0 - k,
                .log10_aT_stderr = k == 1 ? 0.0 : 0.02,
                .log10_bT = physics ? 0.01 * k : 0.0,
                .n_points = 4};
    st.left_out = {{.block = st.shift.label,
                    .quantity = physics ? "stress" : "",
                    .channel = physics ? "Shear Stress" : "Storage modulus",
                    .condition = physics ? "<= 0" : "<= 0 or not finite",
                    .points = {0}}};
    if (physics) st.eta0 = StateEta0{.eta0_Pa_s = 0.1, .relative_stderr = 0.01, .method = "m"};
    s.states.push_back(st);
    flow::ShiftState data{.label = st.shift.label, .temperature_C = st.shift.temperature_C};
    data.x = {1.0, 2.0, 4.0, 8.0};
    data.y = {10.0, 12.0, 15.0, 19.0};
    if (!physics) data.y2 = {5.0, 6.0, 7.0, 8.0};
    run.states.push_back(data);
    if (physics) {
      run.relative.push_back(
          flow::make_relative_viscosity_curve(data.label, data.temperature_C, data.x, data.y, {})
              .value());
    }
  }
  s.fit =
      ShiftFitStats{.reduced_chi2 = 1.2, .iterations = 7, .converged = true, .log10_noise = 0.01};
  s.warnings = {"w1"};
  s.provenance = flow_provenance(json::array(), {{"mode", physics ? "physics" : "free"}});
  return run;
}

TEST(MasterCurveFiles, TheSummaryKeysAreTheContractOfTheFileTheCommandWrites) {
  // The key set of the summary.json `shearrev mastercurve --physics --solvent` wrote before
  // lib/results held it (data/example/flow susp_*.csv), plus the left-out points' entries.
  const std::set<std::string> contract = {"arrhenius",
                                          "arrhenius.Ea_over_R_K",
                                          "arrhenius.Ea_over_R_K_stderr",
                                          "arrhenius.T_ref_C",
                                          "arrhenius.note",
                                          "arrhenius.rms_residual",
                                          "channels",
                                          "channels.x",
                                          "channels.y",
                                          "collapse",
                                          "collapse.after",
                                          "collapse.after[].S",
                                          "collapse.after[].n_curves_compared",
                                          "collapse.after[].n_points_compared",
                                          "collapse.after[].note",
                                          "collapse.before",
                                          "collapse.before[].S",
                                          "collapse.before[].n_curves_compared",
                                          "collapse.before[].n_points_compared",
                                          "collapse.before[].note",
                                          "collapse.metric",
                                          "collapse.physics",
                                          "collapse.physics.S",
                                          "collapse.physics.log10_noise",
                                          "collapse.physics.n_curves_compared",
                                          "collapse.physics.n_points_compared",
                                          "collapse.physics.note",
                                          "convention",
                                          "fit",
                                          "fit.converged",
                                          "fit.iterations",
                                          "fit.log10_noise",
                                          "fit.reduced_chi2",
                                          "mode",
                                          "provenance",
                                          "provenance.inputs",
                                          "provenance.options",
                                          "provenance.tool",
                                          "provenance.tool_version",
                                          "reference",
                                          "reference.anchor_state",
                                          "reference.method",
                                          "schema",
                                          "states",
                                          "states[].eta0_uncertainty",
                                          "states[].eta0_uncertainty.eta0_Pa_s",
                                          "states[].eta0_uncertainty.method",
                                          "states[].eta0_uncertainty.propagated_into",
                                          "states[].eta0_uncertainty.relative_stderr",
                                          "states[].label",
                                          "states[].left_out",
                                          "states[].left_out[].block",
                                          "states[].left_out[].channel",
                                          "states[].left_out[].condition",
                                          "states[].left_out[].n_points",
                                          "states[].left_out[].points",
                                          "states[].left_out[].quantity",
                                          "states[].log10_aT",
                                          "states[].log10_aT_stderr",
                                          "states[].log10_bT",
                                          "states[].log10_bT_stderr",
                                          "states[].n_points",
                                          "states[].temperature_C",
                                          "tref_C",
                                          "warnings",
                                          "wlf",
                                          "wlf.C1",
                                          "wlf.C1_stderr",
                                          "wlf.C2_K",
                                          "wlf.C2_K_stderr",
                                          "wlf.T_ref_C",
                                          "wlf.note",
                                          "wlf.rms_residual"};
  EXPECT_EQ(testing::key_paths(master_curve_summary_json(example(true).summary)), contract);
  // Free shifting: the channels with y2, no physics collapse, no eta0 part, no quantity.
  std::set<std::string> free = contract;
  for (const char* k :
       {"collapse.physics", "collapse.physics.S", "collapse.physics.log10_noise",
        "collapse.physics.n_curves_compared", "collapse.physics.n_points_compared",
        "collapse.physics.note", "states[].eta0_uncertainty.eta0_Pa_s",
        "states[].eta0_uncertainty.method", "states[].eta0_uncertainty.propagated_into",
        "states[].eta0_uncertainty.relative_stderr", "states[].left_out[].quantity"}) {
    free.erase(k);
  }
  free.insert("channels.y2");
  EXPECT_EQ(testing::key_paths(master_curve_summary_json(example(false).summary)), free);
}

TEST(MasterCurveFiles, WritingThenReadingGivesTheSameSummaryInBothModes) {
  for (bool physics : {false, true}) {
    const MasterCurveRun run = example(physics);
    const auto dir = shearrev::testing::scratch_dir(physics ? "mc_files_physics" : "mc_files_free");
    ASSERT_TRUE(write_master_curve(dir, run));
    auto back = read_master_curve(dir);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(master_curve_summary_json(*back), master_curve_summary_json(run.summary));
    EXPECT_EQ(back->physics, physics);
    EXPECT_EQ(back->anchor_state, std::optional<std::size_t>(1));
    EXPECT_TRUE(back->wlf.valid);
    EXPECT_EQ(header(dir / "master_curve.csv"),
              physics ? "temperature_C,stress_Pa,eta_r,eta_r_stderr,stress_reduced_Pa,"
                        "eta_r_reduced,flags"
                      : "temperature_C,x,y,y2,x_reduced,y_reduced,y2_reduced");
    EXPECT_EQ(header(dir / "shifts.csv"),
              "temperature_C,log10_aT,log10_aT_stderr,log10_bT,log10_bT_stderr");
  }
}

TEST(MasterCurveFiles, ALawThatIsNotValidIsWrittenAsNullsAndReadBackAsNotValid) {
  MasterCurveSummary s = example(false).summary;
  s.wlf.valid = false;
  s.fit.reset();
  s.anchor_state.reset();
  const json j = master_curve_summary_json(s);
  EXPECT_TRUE(j["wlf"]["C1"].is_null());
  EXPECT_EQ(j["wlf"]["T_ref_C"], 30.0);
  EXPECT_TRUE(j["fit"].is_null());
  EXPECT_TRUE(j["reference"]["anchor_state"].is_null());
  auto back = parse_master_curve_summary(j, "summary.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_FALSE(back->wlf.valid);
  EXPECT_FALSE(back->fit);
}

TEST(MasterCurveFiles, AWrongTypeIsOneLineNamingTheFileAndTheKey) {
  json j = master_curve_summary_json(example(false).summary);
  j["states"][2]["log10_aT"] = "minus one";
  auto r = parse_master_curve_summary(j, "mc/summary.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("mc/summary.json: states[2].log10_aT"), std::string::npos)
      << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
  json k = master_curve_summary_json(example(false).summary);
  k["wlf"]["note"] = 3;
  r = parse_master_curve_summary(k, "mc/summary.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("mc/summary.json: wlf.note"), std::string::npos)
      << r.error().message;
  json m = master_curve_summary_json(example(false).summary);
  m.erase("schema");
  r = parse_master_curve_summary(m, "mc/summary.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("schema"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace shearrev::results
