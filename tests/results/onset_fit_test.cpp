// The outputs of `shearrev onset` (lib/results/onset_fit): the key set of summary.json as the
// command has written it, the write -> read round trip, and one-line errors naming the file
// and the key.
#include "results/onset_fit.hpp"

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

OnsetRun example(bool simulation) {
  OnsetRun run;
  for (double t : {20.0, 40.0}) {
    const auto curve = flow::make_relative_viscosity_curve("susp.csv: " + std::to_string(t), t,
                                                           std::vector<double>{1.0, 10.0, 100.0},
                                                           std::vector<double>{5.0, 6.0, 20.0});
    OnsetState st{.eta0_source = "--eta0 0.1 Pa s",
                  .eta0_uncertainty_method = "--eta0-stderr / --eta0",
                  .non_positive = {{.quantity = "viscosity",
                                    .channel = std::nullopt,
                                    .condition = "<= 0",
                                    .points = {7, 8}}},
                  .volume_fraction = 0.5,
                  .onset_method = onset_method_text(0.1)};
    st.set_curve(curve.value());
    st.eta0_relative_stderr = 0.02;
    fit::WyartCatesFit& wc = st.wyart_cates;
    wc.params.sigma_star_Pa = 12.0;
    wc.params.form = flow::FrictionFraction::kStretched;
    wc.parameters = {{.name = "sigma_star_Pa",
                      .value = 12.0,
                      .stderr_value = 0.5,
                      .has_stderr = true,
                      .unit = "Pa"},
                     {.name = "phi_0", .value = 0.64, .unit = ""}};
    wc.solver = {.termination = "CONVERGENCE",
                 .converged = true,
                 .iterations = 9,
                 .initial_cost = 3.0,
                 .final_cost = 0.1,
                 .message = "ok"};
    wc.starts = {
        {.sigma_star_start_Pa = 5.0, .sigma_star_Pa = 12.0, .cost = 0.1, .converged = true}};
    wc.rms_ln_residual = 0.02;
    wc.n_points = 3;
    wc.warnings = {"a start hit a bound"};
    st.onset = {.found = t < 30.0,
                .onset_stress_Pa = t < 30.0 ? 8.0 : 0.0,
                .onset_stress_Pa_stderr = t < 30.0 ? 1.0 : 0.0,
                .minimum_viscosity_stress_Pa = 2.0,
                .bootstrap_found_fraction = 0.9,
                .note = t < 30.0 ? "" : "no crossing"};
    if (simulation) {
      st.simulation = fit::SimulationMatch{.sigma0_Pa = 3.0,
                                           .sigma0_Pa_stderr = 0.1,
                                           .has_critical_load = true,
                                           .critical_load_N = 1e-12,
                                           .critical_load_N_stderr = 1e-13,
                                           .has_stderr = true,
                                           .n_points_used = 3,
                                           .rms_ln_residual = 0.05};
      st.simulation->solver.termination = "CONVERGENCE";
    }
    run.summary.states.push_back(st);
    run.curves.push_back(curve.value());
  }
  run.summary.warnings = {"w"};
  run.summary.provenance = flow_provenance(json::array(), json::object());
  return run;
}

TEST(OnsetFiles, TheSummaryKeysAreTheContractOfTheFileTheCommandWrites) {
  // The key set of the summary.json `shearrev onset --solvent --phi` wrote before lib/results
  // held it (data/example/flow susp_*.csv), plus the non-positive points' entries and
  // `simulation` (written with --sim).
  const std::set<std::string> contract = {"provenance",
                                          "provenance.inputs",
                                          "provenance.options",
                                          "provenance.tool",
                                          "provenance.tool_version",
                                          "schema",
                                          "states",
                                          "states[].eta0_Pa_s",
                                          "states[].eta0_relative_stderr",
                                          "states[].eta0_source",
                                          "states[].eta0_uncertainty",
                                          "states[].eta0_uncertainty.method",
                                          "states[].eta0_uncertainty.propagated_into",
                                          "states[].eta0_uncertainty.relative_stderr",
                                          "states[].label",
                                          "states[].n_points",
                                          "states[].n_usable",
                                          "states[].non_positive",
                                          "states[].non_positive[].channel",
                                          "states[].non_positive[].condition",
                                          "states[].non_positive[].n_points",
                                          "states[].non_positive[].points",
                                          "states[].non_positive[].quantity",
                                          "states[].onset",
                                          "states[].onset.bootstrap_found_fraction",
                                          "states[].onset.found",
                                          "states[].onset.method",
                                          "states[].onset.minimum_viscosity_stress_Pa",
                                          "states[].onset.note",
                                          "states[].onset.onset_stress_Pa",
                                          "states[].onset.onset_stress_Pa_stderr",
                                          "states[].temperature_C",
                                          "states[].wyart_cates",
                                          "states[].wyart_cates.form",
                                          "states[].wyart_cates.n_flagged",
                                          "states[].wyart_cates.n_points",
                                          "states[].wyart_cates.parameters",
                                          "states[].wyart_cates.parameters.*",
                                          "states[].wyart_cates.parameters.*.fixed",
                                          "states[].wyart_cates.parameters.*.stderr",
                                          "states[].wyart_cates.parameters.*.unit",
                                          "states[].wyart_cates.parameters.*.value",
                                          "states[].wyart_cates.rms_ln_residual",
                                          "states[].wyart_cates.solver",
                                          "states[].wyart_cates.solver.converged",
                                          "states[].wyart_cates.solver.final_cost",
                                          "states[].wyart_cates.solver.initial_cost",
                                          "states[].wyart_cates.solver.iterations",
                                          "states[].wyart_cates.solver.message",
                                          "states[].wyart_cates.solver.termination",
                                          "states[].wyart_cates.starts",
                                          "states[].wyart_cates.starts[].converged",
                                          "states[].wyart_cates.starts[].cost",
                                          "states[].wyart_cates.starts[].sigma_star_Pa",
                                          "states[].wyart_cates.starts[].sigma_star_start_Pa",
                                          "states[].wyart_cates.starts_disagree",
                                          "states[].wyart_cates.volume_fraction",
                                          "states[].wyart_cates.warnings",
                                          "warnings"};
  EXPECT_EQ(testing::key_paths(onset_summary_json(example(false).summary)), contract);
  std::set<std::string> with_sim = contract;
  for (const char* k :
       {"simulation", "simulation.sigma0_Pa", "simulation.sigma0_Pa_stderr",
        "simulation.viscosity_factor", "simulation.viscosity_factor_stderr",
        "simulation.critical_load_N", "simulation.critical_load_N_stderr",
        "simulation.n_points_used", "simulation.n_points_outside", "simulation.rms_ln_residual",
        "simulation.solver", "simulation.solver.converged", "simulation.solver.final_cost",
        "simulation.solver.initial_cost", "simulation.solver.iterations",
        "simulation.solver.message", "simulation.solver.termination", "simulation.warnings"}) {
    with_sim.insert(std::string("states[].") + k);
  }
  EXPECT_EQ(testing::key_paths(onset_summary_json(example(true).summary)), with_sim);
}

TEST(OnsetFiles, WritingThenReadingGivesTheSameSummary) {
  for (bool simulation : {false, true}) {
    const OnsetRun run = example(simulation);
    const auto dir = shearrev::testing::scratch_dir(simulation ? "onset_files_sim" : "onset_files");
    ASSERT_TRUE(write_onset(dir, run));
    auto back = read_onset(dir);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(onset_summary_json(*back), onset_summary_json(run.summary));
    EXPECT_EQ(back->states[0].wyart_cates.params.form, flow::FrictionFraction::kStretched);
    EXPECT_EQ(back->states[1].onset.found, false);
    EXPECT_EQ(back->states[0].simulation.has_value(), simulation);
    EXPECT_EQ(header(dir / "onset.csv"),
              std::string("temperature_C,sigma_star_Pa,sigma_star_Pa_stderr,onset_stress_Pa,"
                          "onset_stress_Pa_stderr") +
                  (simulation ? ",sigma0_Pa,sigma0_Pa_stderr,critical_load_N,"
                                "critical_load_N_stderr"
                              : ""));
    EXPECT_EQ(header(dir / "fit_curve.csv"),
              "temperature_C,stress_Pa,eta_r,eta_r_stderr,eta_r_model,residual,flags");
  }
}

TEST(OnsetFiles, AWrongTypeIsOneLineNamingTheFileAndTheKey) {
  json j = onset_summary_json(example(true).summary);
  j["states"][1]["wyart_cates"]["starts"][0]["cost"] = "low";
  auto r = parse_onset_summary(j, "onset/summary.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("onset/summary.json: states[1].wyart_cates.starts[0].cost"),
            std::string::npos)
      << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
  json k = onset_summary_json(example(true).summary);
  k["states"][0]["simulation"]["critical_load_N"] = "big";
  r = parse_onset_summary(k, "onset/summary.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("states[0].simulation.critical_load_N"), std::string::npos)
      << r.error().message;
  json m = onset_summary_json(example(false).summary);
  m["states"] = json::object();
  EXPECT_FALSE(parse_onset_summary(m, "onset/summary.json"));
}

}  // namespace
}  // namespace shearrev::results
