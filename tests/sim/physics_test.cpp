// Physics-level checks of the CLM simulator (N = 60-100, a few strain units). SLOW: measured
// once (2026-12-14, RelWithDebInfo, default corrector pcg_reuse, 2-core machine at load ~12,
// WALL seconds): flow curve 217 s, stability sweep 38 s, step halving 162 s, reversal 41 s; all
// passed. They skip in unoptimised (Debug, ASan) builds. Run them with `ctest --preset slow`
// (or -R Slow), not in the CI command.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim/protocol.hpp"
#include "sim/simulation.hpp"

namespace shearrev::sim {
namespace {

#ifdef NDEBUG
constexpr bool kOptimised = true;
#else
constexpr bool kOptimised = false;
#endif

#define SKIP_UNLESS_OPTIMISED() \
  if (!kOptimised) GTEST_SKIP() << "slow physics test: runs in optimised builds only"

SimulationParams phi051(FrictionModel friction, int n = 100) {
  SimulationParams p;
  p.n_particles = n;
  p.volume_fraction = 0.51;
  p.friction = friction;
  p.seed = 3;
  return p;
}

SteadyStateResult steady(const SimulationParams& p, double rate, double strain, double eq) {
  ProtocolParams q;
  q.protocol = Protocol::kSteady;
  q.shear_rate = rate;
  q.strain = strain;
  q.equilibration_strain = eq;
  q.output_interval = 0.05;
  q.blocks = 5;
  auto r = run_protocol(p, q);
  EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
  return r ? r->steady.front() : SteadyStateResult{};
}

TEST(SlowPhysics, FrictionlessViscosityAtPhi051IsOnTheLowBranchAndCLMThickens) {
  SKIP_UNLESS_OPTIMISED();
  // physics.md §5/§7.7: the frictionless branch at phi = 0.51 is of order the WC low plateau
  // (1 - 0.51/0.64)^-2 = 24 (bidisperse simulations: phi_J^0 ~ 0.64-0.66, so 15-30); the
  // frictional (mu = 1) plateau of order (1 - 0.51/0.58)^-2 = 69. N = 100 over 3 strain units
  // fluctuates by +-20 %, hence the wide bands. Measured once (seed 3, N = 100, pcg_reuse):
  // frictionless eta_r(0.1) = 18.9, CLM eta_r(5) = 112.3 (5.9x: thickening).
  const SteadyStateResult none = steady(phi051(FrictionModel::kNone), 0.1, 3.0, 1.0);
  const SteadyStateResult clm = steady(phi051(FrictionModel::kCriticalLoad), 5.0, 3.0, 1.0);
  RecordProperty("eta_frictionless", std::to_string(none.eta_r));
  RecordProperty("eta_clm_high_rate", std::to_string(clm.eta_r));
  EXPECT_GT(none.eta_r, 8.0);
  EXPECT_LT(none.eta_r, 45.0);
  EXPECT_GT(clm.eta_r, 1.5 * none.eta_r);  // thickening between the branches
  EXPECT_GT(clm.frictional_contact_number, 0.5);
  EXPECT_EQ(none.frictional_contact_number, 0.0);
}

TEST(SlowPhysics, StaysFiniteWithBoundedOverlapsAcrossPhiAndRates) {
  SKIP_UNLESS_OPTIMISED();
  for (double phi : {0.40, 0.56}) {
    for (double rate : {1e-2, 1e2}) {
      SimulationParams p = phi051(FrictionModel::kCriticalLoad, 60);
      p.volume_fraction = phi;
      ProtocolParams q;
      q.shear_rate = rate;
      q.strain = 0.5;
      q.equilibration_strain = 0.0;
      q.output_interval = 0.1;
      auto r = run_protocol(p, q);
      ASSERT_TRUE(r.has_value()) << "phi " << phi << " rate " << rate << ": " << r.error().message;
      for (const auto& row : r->samples) {
        ASSERT_TRUE(std::isfinite(row.stress.eta_r)) << phi << " " << rate;
        // Rate-scaled kn = 1e4 keeps overlaps at a few per cent (physics.md §6.9).
        EXPECT_LT(row.stress.max_overlap, 0.2) << phi << " " << rate;
      }
    }
  }
}

TEST(SlowPhysics, HalvingTheStepLimitKeepsIndependentSteadyRunsWithinThreeCombinedErrors) {
  SKIP_UNLESS_OPTIMISED();
  SimulationParams p = phi051(FrictionModel::kCriticalLoad, 60);
  const SteadyStateResult coarse = steady(p, 1.0, 2.0, 0.5);
  p.max_displacement = 1e-3;
  const SteadyStateResult fine = steady(p, 1.0, 2.0, 0.5);
  const double err = std::hypot(coarse.eta_r_stderr, fine.eta_r_stderr);
  RecordProperty("eta_coarse", std::to_string(coarse.eta_r));
  RecordProperty("eta_coarse_stderr", std::to_string(coarse.eta_r_stderr));
  RecordProperty("eta_fine", std::to_string(fine.eta_r));
  RecordProperty("eta_fine_stderr", std::to_string(fine.eta_r_stderr));
  // Same seed, same protocol: trajectories decorrelate (chaos), so the comparison is
  // statistical: within 3 combined standard errors. Measured once (N = 60, gammadot = 1, 2
  // strain after 0.5): disp_max 2e-3 -> 146.4 +- 21.4, 1e-3 -> 119.1 +- 14.3, difference 1.07
  // combined standard errors. bench_sim_study error at N = 100, gammadot = 0.74, 2 strain after
  // 0.5: 4e-3 -> 85.0 +- 16.8, 2e-3 -> 70.8 +- 13.7, 1e-3 -> 74.6 +- 13.3 (halving 2e-3 changes
  // eta_r by 0.2 of its standard error).
  EXPECT_LT(std::abs(coarse.eta_r - fine.eta_r), 3.0 * err + 1e-9)
      << coarse.eta_r << " vs " << fine.eta_r;
}

double window_mean_eta(Simulation& sim, double rate, double strain, double interval) {
  auto eta = mean_viscosity_over(sim, rate, strain, interval);
  EXPECT_TRUE(eta.has_value()) << eta.error().message;
  return eta ? *eta : std::nan("");
}

TEST(SlowPhysics, HalvingTheStepLimitChangesSteadyViscosityByLessThanItsStandardError) {
  SKIP_UNLESS_OPTIMISED();
  // Paired (correlated) comparison, so the time-step bias is measured, not the chaos: one
  // steady trajectory at disp_max 2e-3 is cut into K consecutive windows (its block averages
  // give steady eta_r and its standard error); from the state at the start of every window a
  // second run with disp_max 1e-3 shears the same window. The mean of the K paired differences
  // estimates how much halving the step limit changes eta_r, with its own standard error.
  // Required: the change plus two of its standard errors (a one-sided 97.7 % bound) is below
  // the standard error of steady eta_r — the "less than its standard error", with the
  // statistics of the estimate accounted for.
  SimulationParams p = phi051(FrictionModel::kCriticalLoad, 60);
  auto packing = make_random_packing(p);
  ASSERT_TRUE(packing.has_value());
  auto created = Simulation::create(p, std::move(packing.value()));
  ASSERT_TRUE(created.has_value()) << created.error().message;
  Simulation coarse = std::move(created.value());
  constexpr double kRate = 1.0;
  constexpr double kWindow = 0.4;
  constexpr double kInterval = 0.02;
  constexpr int kWindows = 8;
  window_mean_eta(coarse, kRate, 0.5, 1.0);  // pre-shear to steady state
  SimulationParams fine_params = p;
  fine_params.max_displacement = 0.5 * p.max_displacement;
  std::vector<double> blocks;
  std::vector<double> differences;
  for (int k = 0; k < kWindows; ++k) {
    auto fine = Simulation::create(fine_params, coarse.state());
    ASSERT_TRUE(fine.has_value()) << fine.error().message;
    const double eta_fine = window_mean_eta(fine.value(), kRate, kWindow, kInterval);
    const double eta_coarse = window_mean_eta(coarse, kRate, kWindow, kInterval);
    blocks.push_back(eta_coarse);
    differences.push_back(eta_fine - eta_coarse);
  }
  // One block per window: the mean and the standard error of the mean over the windows.
  const BlockAverage steady_eta = block_average(blocks, kWindows);
  const BlockAverage paired = block_average(differences, kWindows);
  const double eta = steady_eta.mean;
  const double eta_stderr = steady_eta.stderr_;
  const double change = paired.mean;
  const double change_stderr = paired.stderr_;
  RecordProperty("eta_r", std::to_string(eta));
  RecordProperty("eta_r_stderr", std::to_string(eta_stderr));
  RecordProperty("change", std::to_string(change));
  RecordProperty("change_stderr", std::to_string(change_stderr));
  // Measured once (N = 60, gammadot = 1, 8 windows of 0.4 strain after 0.5):
  // eta_r = 124.76 +- 13.85 (block stderr); halving changes it by +0.026 +- 0.0074 (0.02 %, i.e.
  // 0.002 of its standard error). The windows are long enough for the structure to evolve,
  // short enough that the paired runs stay correlated; the independent-run test above is the
  // complementary check over the long-time statistics.
  EXPECT_LT(std::abs(change) + 2.0 * change_stderr, eta_stderr)
      << "eta_r " << eta << " +- " << eta_stderr << ", change " << change << " +- "
      << change_stderr;
}

TEST(SlowPhysics, ReversalDropsTheContactStressAndKeepsTheHydrodynamicPart) {
  SKIP_UNLESS_OPTIMISED();
  SimulationParams p = phi051(FrictionModel::kCriticalLoad, 60);
  ProtocolParams q;
  q.protocol = Protocol::kReversal;
  q.shear_rate = 0.74;
  q.strain = 1.0;
  q.reversals = 1;
  q.equilibration_strain = 0.5;
  q.output_interval = 0.05;
  auto r = run_protocol(p, q);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->reversal.has_value());
  const auto& d = r->reversal->by_type;
  RecordProperty("contact_before", std::to_string(d.contact_before));
  RecordProperty("contact_after", std::to_string(d.contact_after));
  RecordProperty("hydro_after", std::to_string(d.hydro_after));
  // physics.md §6.8: the contact part collapses at reversal. Measured once (N = 60, 1 strain
  // legs): contact 102.7 before -> 21.2 after, hydrodynamic after 9.0.
  EXPECT_LT(d.contact_after, 0.5 * d.contact_before);
  EXPECT_GT(d.hydro_after, 0.0);
}

}  // namespace
}  // namespace shearrev::sim
