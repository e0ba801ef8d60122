// The outputs of `shearrev eta0` (lib/results/eta0_fit): the key set of summary.json as the
// command has written it, the write -> read round trip, the solvent model read back for
// `onset --solvent`, and one-line errors naming the file and the key.
#include "results/eta0_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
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

Eta0Summary example() {
  Eta0Summary s;
  s.fit.model = fit::Eta0ModelKind::kArrhenius;
  s.fit.reference_temperature_C = 30.0;
  s.fit.parameters = {{.name = "Ea_over_R_K",
                       .value = 3000.0,
                       .stderr_value = 5.0,
                       .has_stderr = true,
                       .unit = "K"},
                      {.name = "eta_ref_Pa_s",
                       .value = 0.1,
                       .stderr_value = 1e-4,
                       .has_stderr = true,
                       .unit = "Pa s"},
                      {.name = "T_ref_C", .value = 30.0, .fixed = true, .unit = "C"}};
  s.fit.rms_ln_residual = 0.01;
  s.fit.ln_residuals = {0.01, -0.01};
  s.fit.n_temperatures = 2;
  s.fit.solver = {.termination = "linear least squares",
                  .converged = true,
                  .iterations = 1,
                  .final_cost = 2e-4};
  s.fit.covariance_names = {"Ea_over_R_K", "eta_ref_Pa_s"};
  s.fit.covariance = {25.0, 1e-3, 1e-3, 1e-8};
  for (double t : {20.0, 40.0}) {
    Eta0State st;
    st.plateau.label = "solvent.csv: " + std::to_string(t);
    st.plateau.temperature_C = t;
    st.plateau.eta0_Pa_s = 0.1 * std::exp(3000.0 * (1 / (t + 273.15) - 1 / 303.15));
    st.plateau.eta0_Pa_s_stderr = 1e-4;
    st.plateau.n_points = 20;
    st.plateau.n_flagged = 2;
    st.plateau.estimator = fit::PlateauOptions::Estimator::kSelectedPlateau;
    st.plateau.has_offset = true;
    st.plateau.offset_Pa = 1e-3;
    st.plateau.offset_Pa_stderr = 1e-4;
    st.plateau.torque_offset_N_m = 4e-9;
    st.plateau.n_plateau_points = 8;
    st.plateau.plateau_rate_min_1_per_s = 10.0;
    st.plateau.plateau_rate_max_1_per_s = 100.0;
    st.plateau.torque_floor_N_m = 1e-7;
    st.plateau.relative_noise = 0.01;
    st.plateau.absolute_noise_Pa = 1e-3;
    st.plateau.plateau_selection = "the 8 highest-rate points";
    st.flags = flow::FlagSummary{
        .n_points = 22, .n_usable = 20, .n_below_torque_resolution = 1, .n_non_positive_stress = 1};
    st.non_positive = std::vector<LeftOutPoints>{
        {.quantity = "stress", .channel = "Shear Stress", .condition = "<= 0", .points = {3}}};
    s.states.push_back(st);
  }
  s.plateau = "auto";
  s.warnings = {"w1"};
  s.provenance = flow_provenance(json::array({{{"path", "solvent.csv"}, {"sha256", "ab"}}}),
                                 {{"model", "arrhenius"}});
  return s;
}

TEST(Eta0Files, TheSummaryKeysAreTheContractOfTheFileTheCommandWrites) {
  // The key set of a summary.json written by `shearrev eta0` before lib/results held it (the
  // bundled solvent curves, data/example/flow), plus the non-positive points' entries.
  const std::set<std::string> contract = {"T_ref_C",
                                          "covariance",
                                          "covariance.matrix",
                                          "covariance.names",
                                          "model",
                                          "n_temperatures",
                                          "parameters",
                                          "parameters.*",
                                          "parameters.*.fixed",
                                          "parameters.*.stderr",
                                          "parameters.*.unit",
                                          "parameters.*.value",
                                          "plateau",
                                          "provenance",
                                          "provenance.inputs",
                                          "provenance.options",
                                          "provenance.tool",
                                          "provenance.tool_version",
                                          "rms_ln_residual",
                                          "schema",
                                          "solver",
                                          "solver.converged",
                                          "solver.final_cost",
                                          "solver.iterations",
                                          "solver.termination",
                                          "states",
                                          "states[].absolute_noise_Pa",
                                          "states[].eta0_Pa_s",
                                          "states[].eta0_Pa_s_stderr",
                                          "states[].flags",
                                          "states[].flags.n_below_torque_resolution",
                                          "states[].flags.n_non_positive_shear_rate",
                                          "states[].flags.n_non_positive_stress",
                                          "states[].flags.n_non_positive_viscosity",
                                          "states[].flags.n_not_finite",
                                          "states[].flags.n_points",
                                          "states[].flags.n_usable",
                                          "states[].label",
                                          "states[].ln_residual",
                                          "states[].n_flagged",
                                          "states[].n_plateau_points",
                                          "states[].n_points",
                                          "states[].non_positive",
                                          "states[].non_positive[].channel",
                                          "states[].non_positive[].condition",
                                          "states[].non_positive[].n_points",
                                          "states[].non_positive[].points",
                                          "states[].non_positive[].quantity",
                                          "states[].offset_Pa",
                                          "states[].offset_Pa_stderr",
                                          "states[].plateau",
                                          "states[].plateau_rate_range_1_per_s",
                                          "states[].plateau_selection",
                                          "states[].relative_noise",
                                          "states[].temperature_C",
                                          "states[].torque_floor_N_m",
                                          "states[].torque_offset_N_m",
                                          "warnings"};
  EXPECT_EQ(testing::key_paths(eta0_summary_json(example())), contract);
}

TEST(Eta0Files, WritingThenReadingGivesTheSameSummary) {
  const Eta0Summary s = example();
  const auto dir = shearrev::testing::scratch_dir("eta0_files_round_trip");
  ASSERT_TRUE(write_eta0(dir, s));
  auto back = read_eta0(dir);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(eta0_summary_json(*back), eta0_summary_json(s));
  EXPECT_EQ(back->fit.covariance, s.fit.covariance);
  EXPECT_EQ(back->states[1].plateau.plateau_rate_max_1_per_s, 100.0);
  ASSERT_TRUE(back->states[0].flags && back->states[0].non_positive);
  EXPECT_EQ(back->states[0].non_positive->at(0).points, std::vector<std::size_t>{3});
  EXPECT_EQ(header(dir / "eta0.csv"), "temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points");
  EXPECT_EQ(header(dir / "model_curve.csv"), "temperature_C,eta0_model_Pa_s");
}

TEST(Eta0Files, AVftPrefactorIsNamedAInTheFileAndReadBackAsTheLibrarysName) {
  Eta0Summary s = example();
  s.fit.model = fit::Eta0ModelKind::kVft;
  s.fit.parameters = {{.name = "A_Pa_s", .value = 1e-4},
                      {.name = "B_K", .value = 800.0},
                      {.name = "T0_K", .value = 150.0}};
  s.fit.covariance_names = {"A_Pa_s", "B_K"};
  const json j = eta0_summary_json(s);
  EXPECT_TRUE(j["parameters"].contains("A"));
  EXPECT_EQ(j["covariance"]["names"][0], "A");
  EXPECT_TRUE(j["T_ref_C"].is_null());
  auto back = parse_eta0_summary(j, "s.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_NE(fit::find_parameter(back->fit.parameters, "A_Pa_s"), nullptr);
  EXPECT_EQ(back->fit.covariance_names[0], "A_Pa_s");
}

TEST(Eta0Files, AWrongTypeOrAMissingRequiredKeyIsOneLineNamingTheFileAndTheKey) {
  json j = eta0_summary_json(example());
  j["states"][1]["n_points"] = "twenty";
  auto r = parse_eta0_summary(j, "solvent.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("solvent.json: states[1].n_points"), std::string::npos)
      << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
  json k = eta0_summary_json(example());
  k.erase("model");
  r = parse_eta0_summary(k, "solvent.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("solvent.json: model"), std::string::npos) << r.error().message;
  json m = eta0_summary_json(example());
  m["parameters"]["Ea_over_R_K"]["stderr"] = "small";
  r = parse_eta0_summary(m, "solvent.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("parameters.Ea_over_R_K.stderr"), std::string::npos)
      << r.error().message;
  json w = eta0_summary_json(example());
  w["schema"] = "shearrev.onset.v1";
  EXPECT_FALSE(parse_eta0_summary(w, "solvent.json"));
}

TEST(Eta0Files, TheSolventModelNeedsEveryParameterOfItsModel) {
  const auto dir = shearrev::testing::scratch_dir("eta0_files_solvent");
  json j = eta0_summary_json(example());
  j["parameters"].erase("eta_ref_Pa_s");
  j["covariance"] = nullptr;
  ASSERT_TRUE(write_file_atomic(dir / "solvent.json", j.dump()));
  auto r = read_solvent_model(dir / "solvent.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("parameters.eta_ref_Pa_s missing for model arrhenius"),
            std::string::npos)
      << r.error().message;
  ASSERT_TRUE(write_eta0(dir, example()));
  auto ok = read_solvent_model(dir / "summary.json");
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_NEAR(*ok->eta0_at(30.0), 0.1, 1e-15);
}

}  // namespace
}  // namespace shearrev::results
