// Simulator properties: sparse vs dense solve, momentum conservation, invariance under image
// shifts and across the sheared boundary, power balance, determinism, restart continuity,
// near-touching fuzz.
#include "sim/simulation.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "sim/pair_forces.hpp"
#include "sim/protocol.hpp"
#include "sim/resistance_system.hpp"
#include "sim/units.hpp"

namespace shearrev::sim {
namespace {

SimulationParams small_params(int n, double phi, FrictionModel friction) {
  SimulationParams p;
  p.n_particles = n;
  p.volume_fraction = phi;
  p.friction = friction;
  p.seed = 11;
  p.verlet_skin = 0.3;
  return p;
}

Simulation make_sim(const SimulationParams& p) {
  auto state = make_random_packing(p);
  EXPECT_TRUE(state.has_value()) << state.error().message;
  auto sim = Simulation::create(p, std::move(*state));
  EXPECT_TRUE(sim.has_value()) << sim.error().message;
  return std::move(*sim);
}

/// Shears for `steps` steps so that contacts and near contacts form.
void shear(Simulation& sim, double rate, int steps) {
  for (int k = 0; k < steps; ++k) {
    const Status st = sim.step(rate, 1.0);
    ASSERT_TRUE(st.is_ok()) << st.error().message;
  }
}

TEST(ResistanceSystem, EverySparseBackendMatchesADenseSolve) {
  // Random SPD system with the real block structure: drag diagonal plus lubrication blocks of
  // random pairs at random small gaps.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 30;
  std::vector<std::int32_t> first, second;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (u(rng) < 0.15) {
        first.push_back(i);
        second.push_back(j);
      }
    }
  }
  std::vector<PairResistance> blocks;
  const LubricationLaw lub{};
  for (std::size_t p = 0; p < first.size(); ++p) {
    const Vec3 dir{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5};
    const double ai = first[p] % 2 ? 1.4 : 1.0;
    const double aj = second[p] % 2 ? 1.4 : 1.0;
    const double d = 0.5 * (ai + aj) * (2.0 + 0.4 * u(rng) * u(rng));
    blocks.push_back(lub.evaluate(make_pair_geometry((d / norm(dir)) * dir, ai, aj)));
  }
  Eigen::VectorXd b(6 * n);
  for (int k = 0; k < 6 * n; ++k) b(k) = u(rng) - 0.5;
  Eigen::VectorXd reference;
  for (LinearSolver solver : {LinearSolver::kCholmodSupernodal, LinearSolver::kEigenSimplicialLlt,
                              LinearSolver::kEigenSimplicialLdlt}) {
    ResistanceSystem sys(solver);
    sys.set_pattern(n, first, second);
    for (int i = 0; i < n; ++i) {
      const double a = i % 2 ? 1.4 : 1.0;
      for (int k = 0; k < 3; ++k) sys.add_diagonal_entry(i, k, a);
      for (int k = 3; k < 6; ++k) sys.add_diagonal_entry(i, k, 4.0 / 3.0 * a * a * a);
    }
    for (std::size_t p = 0; p < blocks.size(); ++p) sys.add_pair(p, blocks[p]);
    const std::vector<double> dense = sys.to_dense();
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
        m(dense.data(), 6 * n, 6 * n);
    if (reference.size() == 0) reference = m.ldlt().solve(b);
    ASSERT_TRUE(sys.factorize().is_ok());
    std::vector<double> x(b.data(), b.data() + 6 * n);
    ASSERT_TRUE(sys.solve(x).is_ok());
    const Eigen::Map<const Eigen::VectorXd> xs(x.data(), 6 * n);
    // Condition number here is ~1e3 (gaps >= 0); 1e-9 relative leaves ample room.
    EXPECT_LT((xs - reference).norm(), 1e-9 * reference.norm()) << to_string(solver);
    // A second factorisation reuses the analysis.
    ASSERT_TRUE(sys.factorize().is_ok());
    EXPECT_EQ(sys.analyses(), 1);
  }
}

TEST(ResistanceSystem, ReportsANonPositiveDefiniteMatrixAsAnError) {
  for (LinearSolver solver : {LinearSolver::kCholmodSupernodal, LinearSolver::kEigenSimplicialLlt,
                              LinearSolver::kEigenSimplicialLdlt}) {
    ResistanceSystem sys(solver);
    const std::vector<std::int32_t> none;
    sys.set_pattern(2, none, none);
    for (int k = 0; k < 6; ++k) {
      sys.add_diagonal_entry(0, k, 1.0);
      sys.add_diagonal_entry(1, k, k == 4 ? -1.0 : 1.0);
    }
    const Status st = sys.factorize();
    ASSERT_FALSE(st.is_ok()) << to_string(solver);
    EXPECT_EQ(st.error().code, ErrorCode::kNumerical);
    EXPECT_NE(st.error().message.find("not positive definite"), std::string::npos);
  }
}

TEST(Packing, HasTheRequestedSpeciesVolumeFractionAndNoLargeOverlaps) {
  SimulationParams p;
  p.n_particles = 200;
  p.volume_fraction = 0.45;
  auto s = make_random_packing(p);
  ASSERT_TRUE(s.has_value());
  int large = 0;
  double volume = 0.0;
  for (double a : s->radii) {
    large += a > 1.2;
    volume += 4.0 / 3.0 * M_PI * a * a * a;
  }
  // docs/physics.md §6.2: N = 200, phi = 0.45 -> 147 small + 53 large, L = 13.9626.
  EXPECT_EQ(large, 53);
  EXPECT_NEAR(s->box_size.x, 13.9626, 1e-4);
  EXPECT_NEAR(volume / (s->box_size.x * s->box_size.y * s->box_size.z), 0.45, 1e-12);
}

TEST(Simulation, ConservesMomentumAcrossTheShearedBoundary) {
  // Pair forces are antisymmetric and the pair blocks annihilate uniform translation, so the
  // drag-weighted mean non-affine velocity sum a_i U'_i vanishes.
  auto p = small_params(80, 0.50, FrictionModel::kCriticalLoad);
  Simulation sim = make_sim(p);
  shear(sim, 1.0, 60);
  auto v = sim.velocities(1.0);
  ASSERT_TRUE(v.has_value());
  Vec3 sum{};
  double scale = 0.0;
  for (int i = 0; i < 80; ++i) {
    const double a = sim.radii()[i];
    sum = sum + a * Vec3{(*v)[6 * i], (*v)[6 * i + 1], (*v)[6 * i + 2]};
    scale += a * std::abs((*v)[6 * i]);
  }
  EXPECT_LT(norm(sum), 1e-9 * scale);
}

TEST(Simulation, VelocitiesAreInvariantUnderAUniformTranslationAndImageMoves) {
  auto p = small_params(80, 0.50, FrictionModel::kCriticalLoad);
  Simulation sim = make_sim(p);
  shear(sim, 1.0, 60);
  auto v0 = sim.velocities(1.0);
  ASSERT_TRUE(v0.has_value());
  SimulationState moved = sim.state();
  moved.list_positions.clear();  // rebuild the list from the moved positions
  moved.nonaffine_displacement.clear();
  const LeesEdwardsBox& box = sim.box();
  // Translate everything (crossing the sheared boundary for many particles), and replace
  // particle 0 by its upper LE image.
  for (auto& x : moved.positions) x = box.wrap(x + Vec3{1.3, -2.1, 0.37 * box.lz()});
  moved.positions[0] = moved.positions[0] + Vec3{box.shift(), 0.0, box.lz()};
  auto sim2 = Simulation::create(p, moved);
  ASSERT_TRUE(sim2.has_value());
  auto v1 = sim2->velocities(1.0);
  ASSERT_TRUE(v1.has_value());
  double diff = 0.0;
  double ref = 0.0;
  for (std::size_t k = 0; k < v0->size(); ++k) {
    diff = std::max(diff, std::abs((*v0)[k] - (*v1)[k]));
    ref = std::max(ref, std::abs((*v0)[k]));
  }
  // Only round-off of the separations differs (~1e-15 a) amplified by the conditioning
  // (1/delta = 1e3): 1e-8 relative.
  EXPECT_LT(diff, 1e-8 * ref);
}

class PowerBalance : public ::testing::TestWithParam<FrictionModel> {};

TEST_P(PowerBalance, WorkDoneByTheShearEqualsDissipationPlusStoredEnergyRate) {
  auto p = small_params(80, 0.52, GetParam());
  p.repulsion = GetParam() == FrictionModel::kCoulomb;
  Simulation sim = make_sim(p);
  for (int k = 0; k < 80; ++k) {
    StressSample s;
    ASSERT_TRUE(sim.step(0.5, 1.0, k % 20 == 19 ? &s : nullptr).is_ok());
    if (k % 20 != 19) continue;
    const double rhs = s.dissipation + s.elastic_power;
    // Frictionless (central forces): an identity of the model, round-off only. With tangential
    // springs the torque arm (a_i + a_j vs |r|) leaves a term of relative size ~ overlap
    // (<= 5e-2) times the tangential share of the power; 2e-2 covers it.
    const double tol = GetParam() == FrictionModel::kNone ? 1e-9 : 2e-2;
    EXPECT_NEAR(s.power_input, rhs, tol * std::abs(s.power_input)) << "step " << k;
    EXPECT_GT(s.dissipation, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Friction, PowerBalance,
                         ::testing::Values(FrictionModel::kNone, FrictionModel::kCriticalLoad,
                                           FrictionModel::kCoulomb));

TEST(Simulation, StressGroupingsAddUpToTheSameTotal) {
  // With repulsion the by-source split solves three right-hand sides (imposed flow, contact,
  // repulsion) separately; their stresses must add up to the by-type total of the full solve,
  // which fails if a part of the right-hand side is missing or the solve is not linear.
  auto p = small_params(80, 0.52, FrictionModel::kCriticalLoad);
  p.repulsion = true;
  p.repulsive_force = 0.5;
  Simulation sim = make_sim(p);
  shear(sim, 2.0, 60);
  auto s = sim.measure(2.0);
  ASSERT_TRUE(s.has_value());
  const SymTensor a = s->by_type.total();
  const SymTensor b = s->by_source.total();
  EXPECT_NEAR(a.xz, b.xz, 1e-9 * std::abs(a.xz));
  EXPECT_NEAR(a.xx, b.xx, 1e-9 * std::abs(a.xx));
  EXPECT_NEAR(a.zz, b.zz, 1e-9 * std::abs(a.zz));
  EXPECT_NEAR(s->eta_hydro + s->eta_contact + s->eta_repulsion, s->eta_r, 1e-9 * s->eta_r);
  EXPECT_NEAR(s->eta_hydro_source + s->eta_contact_source + s->eta_repulsion_source, s->eta_r,
              1e-9 * s->eta_r);
  EXPECT_NE(s->eta_repulsion_source, s->eta_repulsion);  // the response to repulsion is there
  EXPECT_GT(s->eta_r, 1.0);
}

TEST(Simulation, ByTypeContactStressIsTheSpringsCountedPairByPair) {
  // By force type, contact = the springs, normal and tangential; the dashpots of touching
  // pairs (their lubrication at h = 0) are hydrodynamic. The springs are recounted here over
  // all pairs (O(N^2)) from the positions and the tangential displacements of the state, with
  // docs/physics.md §6.4's laws; CLM at a high rate so that contacts are frictional.
  // Explicit springs: the force of a contact is then its spring law at the current state
  // (implicit ones add the end-of-step increment, checked by TangentialStiffness).
  auto p = small_params(80, 0.54, FrictionModel::kCriticalLoad);
  p.tangential_springs = TangentialSprings::kExplicit;
  constexpr double kRate = 5.0;
  Simulation sim = make_sim(p);
  shear(sim, kRate, 80);
  auto s = sim.measure(kRate);
  ASSERT_TRUE(s.has_value());
  const SimulationState state = sim.state();
  const double kn = sim.normal_stiffness(kRate);
  const double kt = kn * p.tangential_stiffness_ratio;
  const auto x = sim.positions();
  const auto a = sim.radii();
  double springs_xz = 0.0;
  int touching = 0;
  int frictional = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (std::size_t j = i + 1; j < x.size(); ++j) {
      const PairGeometry g = make_pair_geometry(sim.box().separation(x[i], x[j]), a[i], a[j]);
      if (g.gap >= 0.0) continue;
      ++touching;
      Vec3 f = (-kn * g.abar * (-g.gap)) * g.n;  // on i, pushing it away from j
      for (const ContactRecord& c : state.contacts) {
        if (c.first == static_cast<int>(i) && c.second == static_cast<int>(j)) {
          f = f + (kt * g.abar) * c.tangential_displacement;
          frictional += norm(c.tangential_displacement) > 0.0;
        }
      }
      springs_xz += 0.5 * (g.r.x * f.z + g.r.z * f.x) / sim.box().volume();
    }
  }
  ASSERT_GT(touching, 0);
  ASSERT_GT(frictional, 0);
  const double springs = springs_xz * kSixPi / kRate;
  EXPECT_NEAR(s->eta_contact, springs, 1e-9 * std::abs(s->eta_contact));
  EXPECT_NE(s->eta_contact_dashpot, 0.0);  // the touching pairs' dashpots, inside eta_hydro
}

TEST(Simulation, LfdemDashpotSwitchesTheTouchingPairsSqueezeTo4KnTau) {
  // ContactDashpot::kLfdem (LF_DEM ContactDashpot with contact_relaxation_time tau > 0): a
  // touching pair's squeeze resistance is 4 kn tau instead of 1/delta, the shear terms stay;
  // pairs with a gap keep their lubrication. So the contact relaxation time is tau (rate-scaled
  // kn: in strain) and the resistance of a touching unit pair is XA11 = g1(1) 4 kn tau = kn tau.
  auto p = small_params(80, 0.54, FrictionModel::kNone);
  p.dashpot = ContactDashpot::kLfdem;
  p.contact_relaxation_time = 1e-3;
  Simulation sim = make_sim(p);
  constexpr double kRate = 0.5;
  EXPECT_NEAR(sim.contact_relaxation_time(kRate), 1e-3 / kRate, 1e-15);
  const LubricationLaw lub{{.regularization = p.lubrication_regularization,
                            .cutoff = p.lubrication_cutoff,
                            .tangential = true,
                            .contact_squeeze = 4.0 * p.normal_stiffness * 1e-3}};
  const PairGeometry touching = make_pair_geometry({1.999, 0.0, 0.0}, 1.0, 1.0);
  const PairGeometry apart = make_pair_geometry({2.001, 0.0, 0.0}, 1.0, 1.0);
  const LubricationLaw plain{{.regularization = p.lubrication_regularization}};
  EXPECT_NEAR(lub.scalars(touching).xa, p.normal_stiffness * 1e-3, 1e-9);
  EXPECT_EQ(lub.scalars(touching).ya, plain.scalars(touching).ya);
  EXPECT_EQ(lub.scalars(apart).xa, plain.scalars(apart).xa);
  // And it runs: contacts are 25x softer in squeeze, the viscosity stays finite and positive.
  shear(sim, kRate, 60);
  auto s = sim.measure(kRate);
  ASSERT_TRUE(s.has_value());
  EXPECT_GT(s->eta_r, 1.0);
  EXPECT_TRUE(std::isfinite(s->eta_r));
}

TEST(Simulation, StressletFormulaScalesEachGappedPairByTheContactOverCentreDistance) {
  // LubricationStress::kStresslet measures the same trajectory with the explicit stresslet: the
  // virial times (a_i + a_j)/|r| (velocity part) and its square (E_inf part), for pairs with a
  // gap (tests/sim/stresslet_test.cpp shows the identity pair by pair). The dynamics is the
  // same, so two runs from one state stay identical and only the hydrodynamic stress differs;
  // every gapped pair's lever factor is < 1, so the stresslet's hydrodynamic part is smaller.
  auto p = small_params(80, 0.52, FrictionModel::kCriticalLoad);
  Simulation virial = make_sim(p);
  shear(virial, 1.0, 40);
  SimulationParams q = p;
  q.lubrication_stress = LubricationStress::kStresslet;
  auto stresslet = Simulation::create(q, virial.state());
  ASSERT_TRUE(stresslet.has_value());
  auto a = virial.measure(1.0);
  auto b = stresslet->measure(1.0);
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_EQ(a->eta_contact, b->eta_contact);
  EXPECT_EQ(a->eta_contact_dashpot, b->eta_contact_dashpot);
  EXPECT_LT(b->eta_hydro, a->eta_hydro);
  EXPECT_GT(b->eta_hydro, 0.5 * a->eta_hydro);
}

TEST(Protocol, DirectWindowMeansAreOverStrainNotOverSamples) {
  // Synthetic rows (no simulation): before the reversal eta_hydro = 3, after it
  // eta_hydro(gamma) = 10 + 100 gamma sampled log-spaced (10 per decade from 1e-4, as a trace
  // written without uniform windows would be). The strain mean over 0.01 <= gamma <= 0.2 is
  // 10 + 100 (first + last)/2 over the samples' span, exactly (trapezoidal is exact for a
  // line); the mean over the samples, which crowd at small gamma, is lower.
  ProtocolParams q;
  q.protocol = Protocol::kReversal;
  q.strain = 3.0;
  q.reversals = 1;
  std::vector<RunSample> rows;
  auto add = [&](int leg, double gamma, double hydro, double dashpot) {
    RunSample r;
    r.leg = leg;
    r.segment = leg;
    r.segment_strain = gamma;
    r.stress.eta_hydro = hydro;
    r.stress.eta_contact = 50.0;
    r.stress.eta_contact_dashpot = dashpot;
    r.stress.eta_r = hydro + 50.0;
    rows.push_back(r);
  };
  for (int k = 1; k <= 60; ++k) add(0, 0.05 * k, 3.0, 1.0);
  double sample_mean = 0.0;
  int in_window = 0;
  double first = 1.0, last = 0.0;  // the window's samples span [first, last]
  for (int k = 0; k <= 44; ++k) {
    const double g = 1e-4 * std::pow(10.0, k / 10.0);
    add(1, g, 10.0 + 100.0 * g, 2.0);
    if (g >= 0.01 - 1e-12 && g <= 0.2 + 1e-12) {
      sample_mean += 10.0 + 100.0 * g, ++in_window;
      first = std::min(first, g), last = std::max(last, g);
    }
  }
  sample_mean /= in_window;
  const double strain_mean = 10.0 + 100.0 * 0.5 * (first + last);  // 20.48 (last = 0.1995)
  const ReversalDirect d = summarise_reversals(rows, 1, q);
  EXPECT_NEAR(d.by_type.hydro_after, strain_mean, 1e-9);
  // What a per-sample mean would have reported: 14 samples from 0.01 to 0.2, mean 16.5.
  EXPECT_LT(sample_mean, strain_mean - 3.0);
  EXPECT_NEAR(d.by_type.hydro_before, 3.0, 1e-12);
  EXPECT_NEAR(d.by_type.total_before, 53.0, 1e-12);
  // The dashpots-as-contact grouping moves the dashpot part (1 before, 2 after) to contact.
  EXPECT_NEAR(d.by_type_dashpots_as_contact.hydro_after, strain_mean - 2.0, 1e-9);
  EXPECT_NEAR(d.by_type_dashpots_as_contact.contact_before, 51.0, 1e-12);
  EXPECT_NEAR(d.by_type_all_lubrication.hydro_after, d.by_type.hydro_after, 0.0);
}

TEST(Protocol, EveryAveragingWindowHoldsWindowSamplesOutputsAtAnyOutputInterval) {
  // Decision of issue 13: after a reversal the outputs are log-spaced at the start and at least
  // uniform at the output interval later; the "after" window and the last before_fraction of
  // the leg hold at least window_samples outputs each, with their ends included.
  ProtocolParams q;
  q.strain = 3.0;
  q.output_interval = 0.25;  // coarse: the regular outputs alone would put 2 in the last 10 %
  for (const bool after : {false, true}) {
    const std::vector<double> g = leg_outputs(q.strain, q, after);
    ASSERT_FALSE(g.empty());
    EXPECT_NEAR(g.back(), q.strain, 1e-12);
    int before_window = 0;
    int after_window = 0;
    for (std::size_t k = 0; k < g.size(); ++k) {
      if (k > 0) {
        EXPECT_GT(g[k], g[k - 1]);
        EXPECT_LE(g[k] - g[k - 1], q.output_interval + 1e-12) << g[k];
      }
      before_window += g[k] >= 0.9 * q.strain - 1e-12;
      after_window += g[k] >= q.after_min_strain - 1e-12 && g[k] <= q.after_max_strain + 1e-12;
    }
    EXPECT_GE(before_window, q.window_samples + 1);
    // Inside a window the spacing is uniform (its sample mean is its strain mean).
    std::vector<double> spacing;
    for (std::size_t k = 1; k < g.size(); ++k) {
      if (g[k - 1] >= 0.9 * q.strain - 1e-12) spacing.push_back(g[k] - g[k - 1]);
    }
    for (double h : spacing) EXPECT_NEAR(h, spacing.front(), 1e-12);
    if (after) {
      EXPECT_GE(after_window, q.window_samples + 1);
      EXPECT_NEAR(g.front(), q.first_log_strain, 1e-15);
      EXPECT_NEAR(g[10], 10.0 * q.first_log_strain, 1e-15);  // 10 per decade at the start
    }
  }
}

TEST(Packing, ThatCannotBeRelaxedAboveSixtyPercentIsReportedAsAWarning) {
  SimulationParams p;
  p.n_particles = 100;
  p.volume_fraction = 0.66;  // above random close packing: the overlaps cannot all go
  PackingDiagnostics diag;
  auto s = make_random_packing(p, &diag);
  ASSERT_TRUE(s.has_value()) << s.error().message;
  EXPECT_FALSE(diag.relaxed);
  EXPECT_EQ(diag.sweeps, kPackingSweeps);
  EXPECT_GT(diag.max_overlap, kPackingOverlap);
  ProtocolParams q;
  q.strain = 0.002;
  q.equilibration_strain = 0.0;
  q.output_interval = 0.001;
  auto r = run_protocol(p, q);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_FALSE(r->warnings.empty());
  EXPECT_NE(r->warnings.front().find("did not relax"), std::string::npos) << r->warnings.front();
}

TEST(Simulation, IsDeterministicForASeed) {
  auto p = small_params(80, 0.50, FrictionModel::kCriticalLoad);
  Simulation a = make_sim(p);
  Simulation b = make_sim(p);
  shear(a, 1.0, 40);
  shear(b, 1.0, 40);
  const auto sa = a.state();
  const auto sb = b.state();
  for (std::size_t i = 0; i < sa.positions.size(); ++i) {
    ASSERT_EQ(sa.positions[i].x, sb.positions[i].x);
    ASSERT_EQ(sa.positions[i].z, sb.positions[i].z);
  }
  p.seed = 12;
  Simulation c = make_sim(p);
  EXPECT_NE(c.state().positions[0].x, sa.positions[0].x);
}

TEST(Simulation, ContinuesExactlyFromACopiedState) {
  auto p = small_params(80, 0.52, FrictionModel::kCriticalLoad);
  // 60 steps at kn = 1e4 (the default before issue 13) reach a list rebuild; at the default 5e4
  // the steps are shorter and they do not.
  p.normal_stiffness = 1e4;
  Simulation a = make_sim(p);
  shear(a, 1.0, 40);
  auto b = Simulation::create(p, a.state());
  ASSERT_TRUE(b.has_value());
  const auto rebuilds_before = a.diagnostics().list_rebuilds;
  shear(a, 1.0, 60);
  shear(*b, 1.0, 60);
  EXPECT_GT(a.diagnostics().list_rebuilds, rebuilds_before);  // a rebuild happened after restart
  const auto sa = a.state();
  const auto sb = b->state();
  ASSERT_EQ(sa.contacts.size(), sb.contacts.size());
  for (std::size_t i = 0; i < sa.positions.size(); ++i) {
    ASSERT_EQ(sa.positions[i].x, sb.positions[i].x) << i;
    ASSERT_EQ(sa.positions[i].y, sb.positions[i].y) << i;
    ASSERT_EQ(sa.positions[i].z, sb.positions[i].z) << i;
  }
  EXPECT_EQ(sa.strain, sb.strain);
  EXPECT_EQ(sa.time, sb.time);
}

TEST(Simulation, SurvivesRandomNearTouchingConfigurationsWithoutNaN) {
  // Fuzz-style: pairs placed at gaps from -5e-2 (overlap) to 1e-9 a, random orientations.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 8; ++trial) {
    auto p =
        small_params(60, 0.40, trial % 2 ? FrictionModel::kCriticalLoad : FrictionModel::kCoulomb);
    p.repulsion = trial % 3 == 0;
    p.seed = 100 + trial;
    auto state = make_random_packing(p);
    ASSERT_TRUE(state.has_value());
    for (int k = 0; k + 1 < 60; k += 2) {
      const double ai = state->radii[k];
      const double aj = state->radii[k + 1];
      const double gap = u(rng) < 0.3 ? -5e-2 * u(rng) : std::pow(10.0, -9.0 + 6.0 * u(rng));
      Vec3 dir{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5};
      dir = (1.0 / norm(dir)) * dir;
      state->positions[k + 1] = state->positions[k] + (ai + aj + gap) * dir;
    }
    auto sim = Simulation::create(p, *state);
    ASSERT_TRUE(sim.has_value());
    for (int s = 0; s < 10; ++s) {
      const Status st = sim->step(1.0, 1.0);
      if (!st.is_ok()) {
        // A clear numerical error is acceptable; a crash or NaN is not.
        EXPECT_EQ(st.error().code, ErrorCode::kNumerical) << st.error().message;
        break;
      }
    }
    auto m = sim->measure(1.0);
    if (!m.has_value()) continue;
    EXPECT_TRUE(std::isfinite(m->eta_r));
    EXPECT_TRUE(std::isfinite(m->n1));
    for (const Vec3& x : sim->positions()) ASSERT_TRUE(std::isfinite(x.x + x.y + x.z));
  }
}

TEST(Simulation, ReportsAStepCollapseAsANumericalError) {
  auto p = small_params(60, 0.45, FrictionModel::kNone);
  p.dt_min = 0.05;  // larger than any natural step (<= disp_max = 2e-3 strain)
  p.dt_max = 0.08;
  Simulation sim = make_sim(p);
  const Status st = sim.step(1.0, 1.0);
  ASSERT_FALSE(st.is_ok());
  EXPECT_EQ(st.error().code, ErrorCode::kNumerical);
  EXPECT_NE(st.error().message.find("collapsed"), std::string::npos);
}

}  // namespace
}  // namespace shearrev::sim

namespace shearrev::sim {
namespace {

TEST(ResistanceSystem, PcgWithTheFactorOfANearbyMatrixConvergesToTheDirectSolution) {
  // The corrector's situation: factor the matrix of one configuration, move every gap a little
  // (as one step does), and solve the new matrix by PCG with the old factor.
  const int n = 20;
  std::vector<std::int32_t> first, second;
  for (int i = 0; i + 1 < n; ++i) {
    first.push_back(i);
    second.push_back(i + 1);
  }
  const LubricationLaw lub{};
  auto fill = [&](ResistanceSystem& sys, double gap_shift) {
    sys.clear_values();
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) sys.add_diagonal_entry(i, k, 1.0);
      for (int k = 3; k < 6; ++k) sys.add_diagonal_entry(i, k, 4.0 / 3.0);
    }
    for (std::size_t p = 0; p < first.size(); ++p) {
      const double gap = 1e-3 * static_cast<double>(p % 7) + gap_shift;
      const Vec3 r{std::cos(0.3 * p) * (2.0 + gap), std::sin(0.3 * p) * (2.0 + gap), 0.1};
      sys.add_pair(p, lub.evaluate(make_pair_geometry((2.0 + gap) / norm(r) * r, 1.0, 1.0)));
    }
  };
  for (LinearSolver solver :
       {LinearSolver::kCholmodSupernodal, LinearSolver::kEigenSimplicialLlt}) {
    ResistanceSystem sys(solver);
    sys.set_pattern(n, first, second);
    fill(sys, 0.0);
    ASSERT_TRUE(sys.factorize().is_ok());
    fill(sys, 2e-3);  // gaps up to 3x larger for the nearest pairs: a poor-ish preconditioner
    std::vector<double> b(6 * n);
    for (std::size_t k = 0; k < b.size(); ++k) b[k] = std::sin(0.7 * static_cast<double>(k));
    std::vector<double> x(b.size(), 0.0);
    auto rep = sys.solve_pcg(b, x, 1e-10, 100);
    ASSERT_TRUE(rep.has_value());
    EXPECT_TRUE(rep->converged);
    EXPECT_GT(rep->iterations, 1);  // the old factor is not the new matrix
    std::vector<double> direct = b;
    ASSERT_TRUE(sys.factorize().is_ok());
    ASSERT_TRUE(sys.solve(direct).is_ok());
    double err = 0.0, ref = 0.0;
    for (std::size_t k = 0; k < b.size(); ++k) {
      err = std::max(err, std::abs(x[k] - direct[k]));
      ref = std::max(ref, std::abs(direct[k]));
    }
    // Residual 1e-10 relative; the condition number of this chain (squeeze 1/delta = 1e3 vs
    // drag 1) bounds the solution error by ~1e-7 relative.
    EXPECT_LT(err, 1e-6 * ref) << to_string(solver);
  }
}

/// A copy of a simulation's current resistance matrix through the public interface: diagonal
/// blocks and each listed pair's off-diagonal block, read from its dense form.
ResistanceSystem copy_of_matrix(const Simulation& sim) {
  const ResistanceSystem& rs = sim.resistance();
  const int dim = rs.dimension();
  const int n = dim / 6;
  const std::vector<double> dense = rs.to_dense();
  auto block = [&](int bi, int bj) {
    Block6 out{};
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) out[r * 6 + c] = dense[(6 * bi + r) * dim + 6 * bj + c];
    }
    return out;
  };
  const auto& pairs = sim.pairs();
  ResistanceSystem copy(LinearSolver::kCholmodSupernodal);
  copy.set_pattern(n, pairs.first, pairs.second);
  copy.clear_values();
  for (int i = 0; i < n; ++i) copy.add_diagonal(i, block(i, i));
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    PairResistance pr;
    pr.r12 = block(pairs.first[k], pairs.second[k]);
    copy.add_pair(k, pr);
  }
  return copy;
}

TEST(ResistanceSystem, BlockJacobiCgSolvesASimulatedMatrixToTheDirectSolution) {
  // The matrix of a sheared dense state (touching pairs: squeeze 1/delta = 1e3 against a drag
  // of 1), solved from zero and from a nearby warm start.
  auto p = small_params(80, 0.54, FrictionModel::kCriticalLoad);
  p.corrector = CorrectorSolve::kFactorize;
  Simulation sim = make_sim(p);
  shear(sim, 1.0, 40);
  auto v = sim.velocities(1.0);  // assembles and factorises the current matrix
  ASSERT_TRUE(v.has_value());
  const ResistanceSystem& rs = sim.resistance();
  const int dim = rs.dimension();
  ResistanceSystem copy = copy_of_matrix(sim);
  ASSERT_EQ(copy.to_dense(), rs.to_dense());
  std::vector<double> b(static_cast<std::size_t>(dim));
  rs.multiply(*v, b);
  for (double perturbation : {-1.0, 0.01}) {
    std::vector<double> x(static_cast<std::size_t>(dim), 0.0);
    if (perturbation > 0.0) {
      for (int k = 0; k < dim; ++k) x[k] = (*v)[k] * (1.0 + perturbation * std::sin(1.3 * k));
    }
    auto rep = copy.solve_cg_block_jacobi(b, x, 1e-10, 5000);
    ASSERT_TRUE(rep.has_value()) << rep.error().message;
    EXPECT_TRUE(rep->converged) << rep->relative_residual;
    double err = 0.0, ref = 0.0;
    for (int k = 0; k < dim; ++k) {
      err = std::max(err, std::abs(x[k] - (*v)[k]));
      ref = std::max(ref, std::abs((*v)[k]));
    }
    EXPECT_LT(err, 1e-5 * ref) << "warm start " << perturbation << ", " << rep->iterations
                               << " iterations";
    RecordProperty(perturbation > 0.0 ? "iterations_warm" : "iterations_cold", rep->iterations);
  }
}

TEST(SimulationParams, AutoOrderingIsAmdBelowFiveHundredParticlesAndMetisFromThere) {
  EXPECT_EQ(effective_ordering(FillOrdering::kAuto, 499), FillOrdering::kAmd);
  EXPECT_EQ(effective_ordering(FillOrdering::kAuto, 500), FillOrdering::kMetis);
  EXPECT_EQ(effective_ordering(FillOrdering::kNesdis, 100), FillOrdering::kNesdis);
  EXPECT_EQ(parse_ordering("auto").value(), FillOrdering::kAuto);
  EXPECT_EQ(to_string(FillOrdering::kAuto), "auto");
  EXPECT_EQ(parse_corrector("cg_jacobi").value(), CorrectorSolve::kCgJacobi);
  EXPECT_FALSE(parse_corrector("jacobi").has_value());
  SimulationParams p;
  p.jacobi_max_iterations = 0;
  EXPECT_FALSE(p.validate().is_ok());
}

TEST(Simulation, CgJacobiConvergesWithoutFactorisingAcrossPhiAndRates) {
  // The stability corners of issue 3 (phi 0.40-0.56, rates 1e-2 - 1e2), briefly: block-Jacobi
  // CG must converge at every solve (a fallback would factorise) and keep the state finite.
  for (double phi : {0.40, 0.56}) {
    for (double rate : {1e-2, 1e2}) {
      auto p = small_params(60, phi, FrictionModel::kCriticalLoad);
      p.corrector = CorrectorSolve::kCgJacobi;
      Simulation sim = make_sim(p);
      shear(sim, rate, 120);
      EXPECT_EQ(sim.diagnostics().pcg_fallbacks, 0u) << phi << " " << rate;
      EXPECT_EQ(sim.diagnostics().factorizations, 0u) << phi << " " << rate;
      const double per_solve = static_cast<double>(sim.diagnostics().pcg_iterations) /
                               static_cast<double>(sim.diagnostics().pcg_solves);
      RecordProperty("iterations_phi" + std::to_string(phi) + "_rate" + std::to_string(rate),
                     std::to_string(per_solve));
      for (const Vec3& x : sim.positions()) ASSERT_TRUE(std::isfinite(x.x + x.y + x.z));
    }
  }
}

TEST(Simulation, CgJacobiWithTwoThreadsFollowsTheSerialTrajectory) {
  // Threads change only the order of the sums (products, dot products): over 30 steps the
  // positions agree far below the CG tolerance's effect (1e-6 relative residual) on a step.
  auto p = small_params(60, 0.52, FrictionModel::kCriticalLoad);
  p.corrector = CorrectorSolve::kCgJacobi;
  Simulation serial = make_sim(p);
  shear(serial, 1.0, 30);
  p.threads = 2;
  Simulation threaded = make_sim(p);
  shear(threaded, 1.0, 30);
  double worst = 0.0;
  for (std::size_t i = 0; i < serial.positions().size(); ++i) {
    const Vec3 d = serial.box().separation(serial.positions()[i], threaded.positions()[i]);
    worst = std::max(worst, norm(d));
  }
  EXPECT_LT(worst, 1e-9);
  // The product itself: equal to round-off.
  auto v = threaded.velocities(1.0);
  ASSERT_TRUE(v.has_value());
  const int dim = threaded.resistance().dimension();
  std::vector<double> y1(static_cast<std::size_t>(dim)), y2(static_cast<std::size_t>(dim));
  ResistanceSystem copy = copy_of_matrix(threaded);
  copy.set_threads(1);
  copy.multiply(*v, y1);
  copy.set_threads(2);
  copy.multiply(*v, y2);
  double diff = 0.0, scale = 0.0;
  for (int k = 0; k < dim; ++k) {
    diff = std::max(diff, std::abs(y1[k] - y2[k]));
    scale = std::max(scale, std::abs(y1[k]));
  }
  EXPECT_LT(diff, 1e-13 * scale);
}

TEST(Simulation, EveryCorrectorStrategyFollowsTheSameTrajectoryOverAFewSteps) {
  // kPcg/kPcgReuse solve to a 1e-6 relative residual instead of exactly: over 30 steps the
  // trajectories agree to far better than a step's displacement (2e-3 a).
  auto p = small_params(60, 0.52, FrictionModel::kCriticalLoad);
  p.corrector = CorrectorSolve::kFactorize;
  Simulation ref = make_sim(p);
  shear(ref, 1.0, 30);
  for (CorrectorSolve c :
       {CorrectorSolve::kPcg, CorrectorSolve::kPcgReuse, CorrectorSolve::kCgJacobi}) {
    p.corrector = c;
    Simulation sim = make_sim(p);
    shear(sim, 1.0, 30);
    double worst = 0.0;
    for (std::size_t i = 0; i < ref.positions().size(); ++i) {
      const Vec3 d = ref.box().separation(ref.positions()[i], sim.positions()[i]);
      worst = std::max(worst, norm(d));
    }
    EXPECT_LT(worst, 1e-5) << to_string(c);
    EXPECT_GT(sim.diagnostics().pcg_solves, 0u);
    if (c == CorrectorSolve::kPcgReuse) {
      EXPECT_LT(sim.diagnostics().factorizations, ref.diagnostics().factorizations / 2);
    }
    if (c == CorrectorSolve::kCgJacobi) {
      EXPECT_EQ(sim.diagnostics().factorizations, 0u);  // no stress sample, no fallback
      EXPECT_EQ(sim.diagnostics().pcg_fallbacks, 0u);
    }
  }
}

TEST(Simulation, ContinuesExactlyFromACopiedStateWithEveryCorrectorStrategy) {
  for (CorrectorSolve c : {CorrectorSolve::kFactorize, CorrectorSolve::kPcg}) {
    auto p = small_params(60, 0.52, FrictionModel::kCriticalLoad);
    p.corrector = c;
    Simulation a = make_sim(p);
    shear(a, 1.0, 25);
    auto b = Simulation::create(p, a.state());
    ASSERT_TRUE(b.has_value());
    shear(a, 1.0, 25);
    shear(*b, 1.0, 25);
    for (std::size_t i = 0; i < a.positions().size(); ++i) {
      ASSERT_EQ(a.positions()[i].x, b->positions()[i].x) << to_string(c) << " " << i;
      ASSERT_EQ(a.positions()[i].z, b->positions()[i].z) << to_string(c) << " " << i;
    }
  }
}

}  // namespace
}  // namespace shearrev::sim

namespace shearrev::sim {
namespace {

/// Shears `sim` by exactly `strain` at `rate` (the last step lands on it).
void advance(Simulation& sim, double rate, double strain) {
  const double start = sim.box().strain();
  while (std::abs(sim.box().strain() - start) < strain - 1e-13) {
    const Status st = sim.step(rate, strain - std::abs(sim.box().strain() - start));
    ASSERT_TRUE(st.is_ok()) << st.error().message;
  }
}

TEST(Simulation, ImplicitTangentialSpringsConvergeToTheExplicitTrajectoryAsTheStepShrinks) {
  // Both schemes integrate the same equations and differ by the theta-method's first-order
  // term: from one state, over the same 0.002 strain, the distance between the implicit and
  // the explicit end positions shrinks with disp_max. Measured (N = 60, kn = 1e4, rate 1):
  // disp_max 1e-4 -> 5e-5 -> 2.5e-5 gives 2.15e-5, 1.91e-6, 1.14e-6 a (the first step also
  // removes a stick-slip switch that only the coarse runs take differently; first order
  // would halve).
  auto p = small_params(60, 0.52, FrictionModel::kCriticalLoad);
  Simulation base = make_sim(p);
  shear(base, 1.0, 200);  // contacts form, some stick
  const SimulationState start = base.state();
  std::vector<double> distance;
  for (const double disp : {1e-4, 5e-5, 2.5e-5}) {
    SimulationParams q = p;
    q.max_displacement = disp;
    auto a = Simulation::create(q, start);
    q.tangential_springs = TangentialSprings::kImplicit;
    auto b = Simulation::create(q, start);
    ASSERT_TRUE(a.has_value() && b.has_value());
    advance(*a, 1.0, 0.002);
    advance(*b, 1.0, 0.002);
    double worst = 0.0;
    for (std::size_t i = 0; i < a->positions().size(); ++i) {
      worst = std::max(worst, norm(a->box().separation(a->positions()[i], b->positions()[i])));
    }
    distance.push_back(worst);
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", worst);
    RecordProperty("distance_disp" + std::to_string(disp), text);
  }
  EXPECT_GT(distance[0], 0.0);                // not the same code path
  EXPECT_LT(distance[1], 0.7 * distance[0]);  // measured 0.09
  EXPECT_LT(distance[2], 0.8 * distance[1]);  // measured 0.60 (first order: 0.5)
}

TEST(Simulation, ImplicitTangentialSpringsKeepThePowerBalanceAndRestartExactly) {
  auto p = small_params(60, 0.52, FrictionModel::kCriticalLoad);
  p.tangential_springs = TangentialSprings::kImplicit;
  p.normal_stiffness = 1e5;  // stiff: the implicit term is large (kt abar dt >> resistance)
  Simulation a = make_sim(p);
  for (int k = 0; k < 60; ++k) {
    StressSample s;
    ASSERT_TRUE(a.step(2.0, 1.0, k % 20 == 19 ? &s : nullptr).is_ok());
    if (k % 20 != 19) continue;
    // The measured spring forces are the end-of-step ones the velocities balance, so the
    // power identity holds as for explicit springs (torque-arm term, see PowerBalance).
    EXPECT_NEAR(s.power_input, s.dissipation + s.elastic_power, 2e-2 * std::abs(s.power_input));
    EXPECT_GT(s.dissipation, 0.0);
  }
  auto b = Simulation::create(p, a.state());
  ASSERT_TRUE(b.has_value());
  shear(a, 2.0, 40);
  shear(*b, 2.0, 40);
  for (std::size_t i = 0; i < a.positions().size(); ++i) {
    ASSERT_EQ(a.positions()[i].x, b->positions()[i].x) << i;
    ASSERT_EQ(a.positions()[i].z, b->positions()[i].z) << i;
  }
}

}  // namespace
}  // namespace shearrev::sim

namespace shearrev::sim {
namespace {

TEST(Protocol, OverlapTargetAdjustsKnDuringThePreShearOnlyAndRecordsIt) {
  // LF_DEM-style automatic stiffness, kept to the pre-shear: with a target well below the
  // overlaps of kn = 1e4 (N = 40, phi = 0.52, rate 2: largest overlaps ~1-2 %), kn rises during
  // the 0.6 strain of pre-shear and is the same for the whole measured strain (the steady
  // result records it). Without pre-shear it cannot adjust, and says so.
  SimulationParams p = small_params(40, 0.52, FrictionModel::kCriticalLoad);
  p.normal_stiffness = 1e4;  // the overlaps quoted above (not the default 5e4)
  p.overlap_target = 0.002;
  ProtocolParams q;
  q.shear_rate = 2.0;
  q.strain = 0.1;
  q.equilibration_strain = 0.6;
  q.output_interval = 0.02;
  auto r = run_protocol(p, q);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_GT(r->normal_stiffness, 2.0 * p.normal_stiffness);
  EXPECT_EQ(r->steady.front().kn, r->normal_stiffness);
  q.equilibration_strain = 0.0;
  auto fixed = run_protocol(p, q);
  ASSERT_TRUE(fixed.has_value()) << fixed.error().message;
  EXPECT_EQ(fixed->normal_stiffness, p.normal_stiffness);
  ASSERT_FALSE(fixed->warnings.empty());
  EXPECT_NE(fixed->warnings.front().find("overlap_target"), std::string::npos);
  SimulationParams bad = p;
  bad.overlap_target = 0.5;
  EXPECT_FALSE(bad.validate().is_ok());
}

}  // namespace
}  // namespace shearrev::sim
