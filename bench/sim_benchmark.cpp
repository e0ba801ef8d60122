// Speed of the CLM simulator (issue 3 §5). Figures are reported in the final note of the sim
// work; run: build/release/bench/bench_sim --benchmark_counters_tabular=true
//
//  BM_Step/N          one Heun step (2 assemblies + 2 factorisations) of a sheared CLM system,
//                     phi = 0.51, gammadot as given, counters: steps per unit strain and CPU
//                     seconds per unit strain, and the per-phase share of a step.
//  BM_Factorize/S/N   one numeric factorisation + solve of the resistance matrix of a sheared
//                     N-particle state with back end S (0 CHOLMOD supernodal, 1 Eigen LLT,
//                     2 Eigen LDLT, 3 CHOLMOD simplicial).
// Tables (breakdown per phase, scaling, error curve; process CPU seconds): bench_sim_study.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "sim/simulation.hpp"

namespace shearrev::sim {
namespace {

SimulationParams bench_params(int n, LinearSolver solver = LinearSolver::kCholmodSupernodal) {
  SimulationParams p;
  p.n_particles = n;
  p.volume_fraction = 0.51;
  p.friction = FrictionModel::kCriticalLoad;
  p.friction_coefficient = 1.0;
  p.normal_stiffness = 1e4;
  p.stiffness_scaling = StiffnessScaling::kRate;
  p.max_displacement = 2e-3;
  p.solver = solver;
  return p;
}

/// A sheared configuration (0.5 strain units at the rate) so contacts and near contacts exist.
Simulation& sheared(int n, double rate, LinearSolver solver = LinearSolver::kCholmodSupernodal) {
  static std::map<std::tuple<int, double, int>, std::unique_ptr<Simulation>> cache;
  auto key = std::tuple(n, rate, static_cast<int>(solver));
  auto it = cache.find(key);
  if (it != cache.end()) return *it->second;
  const SimulationParams p = bench_params(n, solver);
  auto state = make_random_packing(p);
  auto created = Simulation::create(p, std::move(state.value()));
  auto sim = std::make_unique<Simulation>(std::move(created.value()));
  const double start = sim->box().strain();
  while (sim->box().strain() - start < 0.5) {
    if (!sim->step(rate, 1.0).is_ok()) break;
  }
  return *cache.emplace(key, std::move(sim)).first->second;
}

void BM_Step(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const double rate = static_cast<double>(st.range(1)) / 100.0;
  Simulation& sim = sheared(n, rate);
  const SimulationDiagnostics d0 = sim.diagnostics();
  const double strain0 = sim.box().strain();
  for (auto _ : st) {
    if (!sim.step(rate, 1.0).is_ok()) st.SkipWithError("step failed");
  }
  const SimulationDiagnostics& d = sim.diagnostics();
  const double strain = sim.box().strain() - strain0;
  const double steps = static_cast<double>(d.steps - d0.steps);
  const double total =
      (d.seconds_neighbors - d0.seconds_neighbors) + (d.seconds_assembly - d0.seconds_assembly) +
      (d.seconds_factorize - d0.seconds_factorize) + (d.seconds_solve - d0.seconds_solve) +
      (d.seconds_forces - d0.seconds_forces) + (d.seconds_stress - d0.seconds_stress);
  st.counters["steps_per_strain"] = steps / strain;
  st.counters["share_neighbors"] = (d.seconds_neighbors - d0.seconds_neighbors) / total;
  st.counters["share_assembly"] = (d.seconds_assembly - d0.seconds_assembly) / total;
  st.counters["share_factorize"] = (d.seconds_factorize - d0.seconds_factorize) / total;
  st.counters["share_solve"] = (d.seconds_solve - d0.seconds_solve) / total;
  st.counters["share_forces"] = (d.seconds_forces - d0.seconds_forces) / total;
  st.counters["cpu_s_per_strain"] = total / strain;  // process CPU seconds (simulation.cpp)
  st.counters["nnz"] = static_cast<double>(sim.resistance().nonzeros());
}
BENCHMARK(BM_Step)
    ->ArgsProduct({{250, 500, 1000, 2000}, {74}})
    ->Args({500, 10})
    ->Args({500, 500})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(5.0);

void BM_Factorize(benchmark::State& st) {
  const auto solver = static_cast<LinearSolver>(st.range(0));
  Simulation& sim = sheared(static_cast<int>(st.range(1)), 0.74, solver);
  // Refactorise the current matrix: cost of one numeric factorisation + one solve.
  auto& system = const_cast<ResistanceSystem&>(sim.resistance());
  std::vector<double> b(static_cast<std::size_t>(system.dimension()), 1.0);
  for (auto _ : st) {
    if (!system.factorize().is_ok()) st.SkipWithError("factorisation failed");
    std::fill(b.begin(), b.end(), 1.0);
    if (!system.solve(b).is_ok()) st.SkipWithError("solve failed");
    benchmark::DoNotOptimize(b.data());
  }
  st.SetLabel(std::string(to_string(solver)));
}
BENCHMARK(BM_Factorize)
    ->ArgsProduct({{0, 1, 2, 3}, {250, 500}})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace shearrev::sim

BENCHMARK_MAIN();
