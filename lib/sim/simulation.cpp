#include "sim/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <type_traits>

#include "core/check.hpp"
#include "core/cpu_clock.hpp"
#include "sim/pair_forces.hpp"
#include "sim/pair_loop.hpp"
#include "sim/units.hpp"

namespace shearrev::sim {
namespace {

/// Phase timers read the CPU clock of the calling thread (not wall time): the figures stay
/// meaningful on a loaded machine, and a sweep running several simulations in parallel threads
/// gets each run's own CPU time (a run is single-threaded: OpenBLAS is pinned to one thread).
struct Clock {
  using time_point = double;
  static double now() { return thread_cpu_seconds(); }
};
double seconds_since(double t0) { return Clock::now() - t0; }

/// Portable uniform double in [0, 1) from a 64-bit engine (std::uniform_real_distribution is
/// implementation-defined; this keeps packings identical across standard libraries).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

Vec3 translational(std::span<const double> v, int i) {
  return {v[6 * i], v[6 * i + 1], v[6 * i + 2]};
}
Vec3 rotational(std::span<const double> v, int i) {
  return {v[6 * i + 3], v[6 * i + 4], v[6 * i + 5]};
}
void add_to(double* v, int i, const Vec3& f, const Vec3& t) {
  v[6 * i] += f.x;
  v[6 * i + 1] += f.y;
  v[6 * i + 2] += f.z;
  v[6 * i + 3] += t.x;
  v[6 * i + 4] += t.y;
  v[6 * i + 5] += t.z;
}
SymTensor virial(const Vec3& r, const Vec3& f, double inv_volume) {
  SymTensor s;
  s.xx = r.x * f.x * inv_volume;
  s.yy = r.y * f.y * inv_volume;
  s.zz = r.z * f.z * inv_volume;
  s.xy = 0.5 * (r.x * f.y + r.y * f.x) * inv_volume;
  s.xz = 0.5 * (r.x * f.z + r.z * f.x) * inv_volume;
  s.yz = 0.5 * (r.y * f.z + r.z * f.y) * inv_volume;
  return s;
}
/// E_inf r for simple shear u = gammadot z e_x.
Vec3 strain_rate_times(double shear_rate, const Vec3& r) {
  return {0.5 * shear_rate * r.z, 0.0, 0.5 * shear_rate * r.x};
}
/// 6-vector y = B x for a row-major 6x6 block, x given as 6 doubles.
void block_times(const Block6& b, const double* x, double* y) {
  for (int r = 0; r < 6; ++r) {
    double s = 0.0;
    for (int c = 0; c < 6; ++c) s += b[r * 6 + c] * x[c];
    y[r] = s;
  }
}
/// y = B^T x.
void block_transpose_times(const Block6& b, const double* x, double* y) {
  for (int c = 0; c < 6; ++c) {
    double s = 0.0;
    for (int r = 0; r < 6; ++r) s += b[r * 6 + c] * x[r];
    y[c] = s;
  }
}
/// Generalised pair force (-R w) for the 12-vector w = (w_i, w_j): returns on i and on j.
void pair_resistive_force(const PairResistance& rb, const double* wi, const double* wj, double* fi,
                          double* fj) {
  double a[6], b[6];
  block_times(rb.r11, wi, a);
  block_times(rb.r12, wj, b);
  for (int k = 0; k < 6; ++k) fi[k] = -(a[k] + b[k]);
  block_transpose_times(rb.r12, wi, a);
  block_times(rb.r22, wj, b);
  for (int k = 0; k < 6; ++k) fj[k] = -(a[k] + b[k]);
}

/// Squeeze coefficient of a touching pair: 1/delta (lubrication at h = 0), or LF_DEM's
/// 4 kn tau. kn and tau carry the same rate scaling (both in LF_DEM's "h" units, or both fixed),
/// so 4 kn tau is the same at every rate.
double contact_squeeze(const SimulationParams& p) {
  return p.dashpot == ContactDashpot::kLfdem ? 4.0 * p.normal_stiffness * p.contact_relaxation_time
                                             : 1.0 / p.lubrication_regularization;
}

/// The one friction dispatch: calls f with the run's friction law and its parameters
/// (NoFriction, CoulombFriction or CriticalLoadFriction); the pair passes are templates on it.
template <class F>
decltype(auto) visit_friction(const SimulationParams& p, F&& f) {
  switch (p.friction) {
    case FrictionModel::kCoulomb:
      return f(CoulombFriction{.mu = p.friction_coefficient});
    case FrictionModel::kCriticalLoad:
      return f(
          CriticalLoadFriction{.mu = p.friction_coefficient, .critical_load = p.critical_load});
    case FrictionModel::kNone:
      break;
  }
  return f(NoFriction{});
}

LubricationLaw make_lubrication(const SimulationParams& p) {
  return LubricationLaw{
      {.regularization = p.lubrication_regularization,
       .cutoff = p.lubrication_cutoff,
       .tangential = p.lubrication == LubricationModel::kTangential,
       .contact_squeeze = p.dashpot == ContactDashpot::kLfdem ? contact_squeeze(p) : 0.0}};
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Packing
// ------------------------------------------------------------------------------------------
Expected<SimulationState> make_random_packing(const SimulationParams& params,
                                              PackingDiagnostics* diagnostics) {
  SHEARREV_RETURN_IF_ERROR(params.validate());
  const int n = params.n_particles;
  const double big = params.size_ratio;
  const double share = params.large_volume_share;
  // Number of large spheres so that they carry `share` of the particle volume.
  const double big3 = big * big * big;
  const double large_number_fraction = (share / big3) / (share / big3 + (1.0 - share));
  const int n_large = static_cast<int>(std::lround(n * large_number_fraction));
  const int n_small = n - n_large;
  const double particle_volume = (4.0 / 3.0) * std::numbers::pi * (n_small + n_large * big3);
  const double length = std::cbrt(particle_volume / params.volume_fraction);
  SimulationState s;
  s.box_size = {length, length, length};
  s.radii.assign(static_cast<std::size_t>(n), 1.0);
  for (int i = n_small; i < n; ++i) s.radii[i] = big;
  std::mt19937_64 rng(params.seed);
  s.positions.resize(static_cast<std::size_t>(n));
  for (auto& p : s.positions) {
    p.x = uniform01(rng) * length;
    p.y = uniform01(rng) * length;
    p.z = uniform01(rng) * length;
  }
  // Steepest descent on the soft harmonic energy sum overlap^2/2 (Jacobi sweeps, each pair
  // pushed apart by 0.4 of its overlap shared by both), until the largest overlap < 1e-3 abar.
  LeesEdwardsBox box(length, length, length);
  CellList cells;
  PairList pairs;
  const NeighborCriterion contacts{.reach_per_abar = 0.0, .reach_fixed = 0.0};
  std::vector<Vec3> move(static_cast<std::size_t>(n));
  bool relaxed = false;
  double worst = 0.0;
  int sweeps = 0;
  for (int sweep = 0; sweep < kPackingSweeps; ++sweep, ++sweeps) {
    cells.build(s.positions, s.radii, box, contacts, pairs);
    std::fill(move.begin(), move.end(), Vec3{});
    worst = 0.0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const int i = pairs.first[p];
      const int j = pairs.second[p];
      const PairGeometry g = make_pair_geometry(box.separation(s.positions[i], s.positions[j]),
                                                s.radii[i], s.radii[j]);
      if (g.gap >= 0.0) continue;
      worst = std::max(worst, -g.reduced_gap);
      const Vec3 d = (0.4 * 0.5 * (-g.gap)) * g.n;
      move[i] = move[i] - d;
      move[j] = move[j] + d;
    }
    if (worst < kPackingOverlap) {
      relaxed = true;
      break;
    }
    for (int i = 0; i < n; ++i) s.positions[i] = box.wrap(s.positions[i] + move[i]);
  }
  if (!relaxed && params.volume_fraction < 0.6) {
    return make_error(ErrorCode::kNumerical,
                      "packing: overlaps did not relax at phi = {} with N = {} ({} sweeps; "
                      "largest overlap {:.3g} abar, expected < {:.3g})",
                      params.volume_fraction, n, kPackingSweeps, worst, kPackingOverlap);
  }
  if (diagnostics != nullptr) {
    *diagnostics = {.relaxed = relaxed, .max_overlap = worst, .sweeps = sweeps};
  }
  for (auto& p : s.positions) p = box.wrap(p);
  return s;
}

// ------------------------------------------------------------------------------------------
// Construction and state
// ------------------------------------------------------------------------------------------
Simulation::Simulation(const SimulationParams& params)
    : params_(params),
      resistance_(params.solver, effective_ordering(params.ordering, params.n_particles)) {
  resistance_.set_threads(params.threads);
}

Expected<Simulation> Simulation::create(const SimulationParams& params, SimulationState state) {
  SHEARREV_RETURN_IF_ERROR(params.validate());
  const std::size_t n = state.positions.size();
  if (n < 2 || state.radii.size() != n) {
    return make_error(ErrorCode::kInvalidArgument,
                      "simulation state: {} positions and {} radii (need equal counts >= 2)", n,
                      state.radii.size());
  }
  if (!(state.box_size.x > 0 && state.box_size.y > 0 && state.box_size.z > 0)) {
    return make_error(ErrorCode::kInvalidArgument, "simulation state: box size must be > 0");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = state.positions[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) ||
        !(state.radii[i] > 0.0) || !std::isfinite(state.radii[i])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "simulation state: particle {} has a non-finite position or a radius "
                        "<= 0",
                        i);
    }
  }
  double a_max = 0.0;
  for (double a : state.radii) a_max = std::max(a_max, a);
  const double min_side = std::min({state.box_size.x, state.box_size.y, state.box_size.z});
  Simulation sim(params);
  sim.criterion_.reach_per_abar = params.lubrication_cutoff;
  double extra = 0.0;
  if (params.repulsion) {
    const RepulsionLaw rep{
        {.amplitude = params.repulsive_force, .debye_length = params.debye_length}};
    extra = std::max(0.0, rep.range() - params.lubrication_cutoff * 1.0);
  }
  sim.criterion_.reach_fixed = params.verlet_skin + extra;
  if (2.0 * sim.criterion_.cutoff(a_max, a_max) > min_side) {
    return make_error(ErrorCode::kInvalidArgument,
                      "simulation box side {} is smaller than twice the interaction reach {} "
                      "(too few particles or too large a skin)",
                      min_side, sim.criterion_.cutoff(a_max, a_max));
  }
  sim.n_ = static_cast<int>(n);
  sim.box_ = LeesEdwardsBox(state.box_size.x, state.box_size.y, state.box_size.z);
  sim.time_ = state.time;
  sim.steps_ = state.steps;
  sim.pos_ = std::move(state.positions);
  sim.radii_ = std::move(state.radii);
  const bool restart = state.list_positions.size() == n && state.nonaffine_displacement.size() == n;
  std::sort(state.contacts.begin(), state.contacts.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : a.second < b.second;
  });
  if (restart) {
    sim.rebuild_list(state.list_positions, state.list_strain, state.contacts);
    sim.nonaffine_ = std::move(state.nonaffine_displacement);
    sim.strain_travel_ = state.strain_travel;
  } else {
    sim.rebuild_list(sim.pos_, state.strain, state.contacts);
  }
  sim.box_.set_strain(state.strain);
  sim.v0_.assign(6 * n, 0.0);
  sim.v1_.assign(6 * n, 0.0);
  sim.pos1_.resize(n);
  sim.last_dt_ = state.last_dt;
  if (params.corrector == CorrectorSolve::kPcgReuse && state.factor_positions.size() == n) {
    // Rebuild the held preconditioner exactly: the matrix depends on the geometry and, with
    // implicit springs, on kt dt and the sticking contacts of that assembly.
    std::vector<double> scratch(6 * n);
    std::vector<std::uint8_t> sticking(sim.pairs_.size(), 0);
    {
      std::sort(state.factor_sticking.begin(), state.factor_sticking.end());
      std::size_t h = 0;
      for (std::size_t p = 0; p < sim.pairs_.size(); ++p) {
        const auto key = std::pair(sim.pairs_.first[p], sim.pairs_.second[p]);
        while (h < state.factor_sticking.size() && state.factor_sticking[h] < key) ++h;
        if (h < state.factor_sticking.size() && state.factor_sticking[h] == key) sticking[p] = 1;
      }
    }
    const SimulationDiagnostics before = sim.diag_;
    SHEARREV_RETURN_IF_ERROR(sim.solve_velocities(state.factor_positions, state.factor_strain, 1.0,
                                                  scratch, nullptr, false, {}, state.factor_kt_dt,
                                                  &sticking));
    sim.box_.set_strain(state.strain);
    sim.last_pcg_iterations_ = state.last_pcg_iterations;
    sim.diag_ = before;  // the rebuilt preconditioner is not a step's work
  }
  return sim;
}

std::vector<ContactRecord> Simulation::contact_history() const {
  std::vector<ContactRecord> out;
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const Vec3& xi = xi_t_[p];
    const int i = pairs_.first[p];
    const int j = pairs_.second[p];
    const Vec3 r = box_.separation(pos_[i], pos_[j]);
    if (norm(r) < radii_[i] + radii_[j] || xi.x != 0.0 || xi.y != 0.0 || xi.z != 0.0) {
      out.push_back({pairs_.first[p], pairs_.second[p], xi});
    }
  }
  return out;
}

void Simulation::rebuild_list(std::span<const Vec3> reference, double reference_strain,
                              const std::vector<ContactRecord>& history) {
  const auto t0 = Clock::now();
  const double current_strain = box_.strain();
  box_.set_strain(reference_strain);
  cells_.build(reference, radii_, box_, criterion_, pairs_);
  box_.set_strain(current_strain);
  list_pos_.assign(reference.begin(), reference.end());
  list_strain_ = reference_strain;
  nonaffine_.assign(static_cast<std::size_t>(n_), Vec3{});
  strain_travel_ = 0.0;
  xi_t_.assign(pairs_.size(), Vec3{});
  // Both lists are in lexicographic order: merge.
  std::size_t h = 0;
  for (std::size_t p = 0; p < pairs_.size() && h < history.size(); ++p) {
    const auto key = std::pair(pairs_.first[p], pairs_.second[p]);
    while (h < history.size() && std::pair(history[h].first, history[h].second) < key) ++h;
    if (h < history.size() && std::pair(history[h].first, history[h].second) == key) {
      xi_t_[p] = history[h].tangential_displacement;
    }
  }
  resistance_.set_pattern(n_, pairs_.first, pairs_.second);
  ++diag_.list_rebuilds;
  diag_.seconds_neighbors += seconds_since(t0);
}

SimulationState Simulation::state() const {
  SimulationState s;
  s.positions = pos_;
  s.radii = radii_;
  s.box_size = {box_.lx(), box_.ly(), box_.lz()};
  s.strain = box_.strain();
  s.time = time_;
  s.steps = steps_;
  s.contacts = contact_history();
  s.list_positions = list_pos_;
  s.list_strain = list_strain_;
  s.nonaffine_displacement = nonaffine_;
  s.strain_travel = strain_travel_;
  if (params_.corrector == CorrectorSolve::kPcgReuse && resistance_.has_factor()) {
    s.factor_positions = factor_pos_;
    s.factor_strain = factor_strain_;
    s.last_pcg_iterations = last_pcg_iterations_;
    s.factor_kt_dt = factor_kt_dt_;
    for (std::size_t p = 0; p < factor_sticking_.size() && p < pairs_.size(); ++p) {
      if (factor_sticking_[p] != 0)
        s.factor_sticking.emplace_back(pairs_.first[p], pairs_.second[p]);
    }
  }
  s.last_dt = last_dt_;
  return s;
}

double Simulation::normal_stiffness(double shear_rate) const {
  return params_.stiffness_scaling == StiffnessScaling::kRate
             ? params_.normal_stiffness * std::abs(shear_rate)
             : params_.normal_stiffness;
}

double Simulation::contact_relaxation_time(double shear_rate) const {
  // Dashpot at contact XA = a g1(1) squeeze = 0.25 squeeze (unit spheres) against kn * abar,
  // squeeze = 1/delta (lubrication at h = 0) or 4 kn tau (LF_DEM's dashpot).
  const double kn = normal_stiffness(shear_rate);
  return kn > 0 ? 0.25 * contact_squeeze(params_) / kn : 0.0;
}

// ------------------------------------------------------------------------------------------
// Assembly and solve
// ------------------------------------------------------------------------------------------
template <class Friction, bool kRepulsion>
void Simulation::assemble(const Friction& law, std::span<const Vec3> x, double shear_rate,
                          double kn, double* rhs, double* parts, double kt_dt,
                          const std::vector<std::uint8_t>* forced_sticking, bool cap_history) {
  const LubricationLaw lub = make_lubrication(params_);
  const Vec3 omega_inf{0.0, 0.5 * shear_rate, 0.0};
  const NormalContactLaw spring{{.stiffness = kn}};
  const double kt = kn * params_.tangential_stiffness_ratio;
  const TangentialSpringLaw tangential{{.stiffness = kt}};
  const RepulsionLaw rep{
      {.amplitude = params_.repulsive_force, .debye_length = params_.debye_length}};
  const std::size_t dim = 6 * static_cast<std::size_t>(n_);
  double* part_e = parts;
  double* part_c = parts != nullptr ? parts + dim : nullptr;
  double* part_r = parts != nullptr ? parts + 2 * dim : nullptr;
  const double cutoff = params_.lubrication_cutoff;
  const PairReach reach{.per_abar = cutoff, .beyond_contact = kRepulsion ? rep.range() : 0.0};
  // cap_history: the friction caps of these positions (apply_friction_law) are applied to the
  // tangential history first, in this walk, as a separate pass before it would (step()).
  auto far = [&](std::size_t p) {
    if constexpr (Friction::kHasTangential) {
      if (cap_history) xi_t_[p] = {};
    }
  };
  auto near = [&](std::size_t p, int i, int j, const PairGeometry& g) {
    const Vec3& r = g.r;
    if constexpr (Friction::kHasTangential) {
      if (cap_history) {
        if (in_history_contact(g)) {
          apply_friction_law(law, spring.evaluate(g), kt * g.abar, g.n, xi_t_[p]);
        } else {
          xi_t_[p] = {};
        }
      }
    }
    if (g.reduced_gap < cutoff) {
      const PairResistance rb = lub.evaluate(g);
      if constexpr (Friction::kHasTangential) {
        // Implicit tangential spring of a sticking contact (TangentialSprings::kImplicit): the
        // matrix gains c B^T B (c = kt abar dt) and the right-hand side -c B^T B w_aff, the
        // end-of-step spring force of the imposed flow's relative surface motion.
        bool sticking = false;
        if (kt_dt > 0.0 && g.gap < 0.0) {
          if (forced_sticking != nullptr) {
            sticking = (*forced_sticking)[p] != 0;
          } else {
            // A sliding contact sits on its cap (apply_friction rescaled it there, to
            // round-off): the margin keeps round-off from deciding the state.
            const double cap = law.limit(spring.evaluate(g));
            sticking = cap >= 0.0 && kt * g.abar * norm(xi_t_[p]) < (1.0 - 1e-6) * cap;
          }
        }
        sticking_[p] = sticking ? 1 : 0;
        if (sticking) {
          const PairResistance k = tangential_stiffness(g, kt_dt * g.abar);
          PairResistance sum = rb;
          for (std::size_t e = 0; e < sum.r11.size(); ++e) {
            sum.r11[e] += k.r11[e];
            sum.r12[e] += k.r12[e];
            sum.r22[e] += k.r22[e];
          }
          resistance_.add_pair(p, sum);
          const double wi[6] = {0.0, 0.0, 0.0, omega_inf.x, omega_inf.y, omega_inf.z};
          const double wj[6] = {shear_rate * r.z, 0.0, 0.0, omega_inf.x, omega_inf.y, omega_inf.z};
          double fi[6], fj[6];
          pair_resistive_force(k, wi, wj, fi, fj);
          for (int q = 0; q < 6; ++q) {
            rhs[6 * i + q] += fi[q];
            rhs[6 * j + q] += fj[q];
          }
          if (part_c != nullptr) {
            for (int q = 0; q < 6; ++q) {
              part_c[6 * i + q] += fi[q];
              part_c[6 * j + q] += fj[q];
            }
          }
        } else {
          resistance_.add_pair(p, rb);
        }
      } else {
        resistance_.add_pair(p, rb);
      }
      // -R e_E with e_E = (0, 0, E r, 0): only the U_j columns are driven.
      const Vec3 er = strain_rate_times(shear_rate, r);
      const double wj[6] = {er.x, er.y, er.z, 0.0, 0.0, 0.0};
      const double wi[6] = {0, 0, 0, 0, 0, 0};
      double fi[6], fj[6];
      pair_resistive_force(rb, wi, wj, fi, fj);
      for (int k = 0; k < 6; ++k) {
        rhs[6 * i + k] += fi[k];
        rhs[6 * j + k] += fj[k];
      }
      if (part_e != nullptr) {
        for (int k = 0; k < 6; ++k) {
          part_e[6 * i + k] += fi[k];
          part_e[6 * j + k] += fj[k];
        }
      }
    }
    if (g.gap < 0.0) {
      const ContactForce c = contact_force<Friction>(spring, tangential, g, xi_t_[p]);
      Vec3 fi = c.normal;
      Vec3 ti{};
      Vec3 tj{};
      if constexpr (Friction::kHasTangential) {
        fi = fi + c.tangential;
        ti = cross((g.ai) * g.n, c.tangential);
        tj = cross((g.aj) * g.n, c.tangential);
      }
      const Vec3 fj = -1.0 * fi;
      add_to(rhs, i, fi, ti);
      add_to(rhs, j, fj, tj);
      if (part_c != nullptr) {
        add_to(part_c, i, fi, ti);
        add_to(part_c, j, fj, tj);
      }
    }
    if constexpr (kRepulsion) {
      const double fr = rep.evaluate(g);
      if (fr > 0.0) {
        const Vec3 fi = (-fr) * g.n;
        add_to(rhs, i, fi, {});
        add_to(rhs, j, -1.0 * fi, {});
        if (part_r != nullptr) {
          add_to(part_r, i, fi, {});
          add_to(part_r, j, -1.0 * fi, {});
        }
      }
    }
  };
  for_each_pair(pairs_, box_, x, radii_, reach, near, far);
}

void Simulation::dispatch_assemble(std::span<const Vec3> x, double shear_rate, double* rhs,
                                   double* parts, double kt_dt,
                                   const std::vector<std::uint8_t>* forced_sticking,
                                   bool cap_history) {
  const double kn = normal_stiffness(shear_rate);
  sticking_.assign(pairs_.size(), 0);
  assembled_kt_dt_ = params_.friction == FrictionModel::kNone ? 0.0 : kt_dt;
  visit_friction(params_, [&](const auto& law) {
    using Friction = std::decay_t<decltype(law)>;
    const double kt_dt_law = Friction::kHasTangential ? kt_dt : 0.0;
    const auto* forced = Friction::kHasTangential ? forced_sticking : nullptr;
    if (params_.repulsion) {
      assemble<Friction, true>(law, x, shear_rate, kn, rhs, parts, kt_dt_law, forced, cap_history);
    } else {
      assemble<Friction, false>(law, x, shear_rate, kn, rhs, parts, kt_dt_law, forced, cap_history);
    }
  });
}

Status Simulation::solve_velocities(std::span<const Vec3> x, double strain, double shear_rate,
                                    std::span<double> vel, std::vector<double>* rhs_parts,
                                    bool reuse_factor, std::span<const double> guess, double kt_dt,
                                    const std::vector<std::uint8_t>* forced_sticking,
                                    bool cap_history) {
  auto t0 = Clock::now();
  box_.set_strain(strain);
  resistance_.clear_values();
  std::fill(vel.begin(), vel.end(), 0.0);
  const double drag = params_.drag_coefficient;
  for (int i = 0; i < n_; ++i) {
    const double a = radii_[i];
    for (int k = 0; k < 3; ++k) resistance_.add_diagonal_entry(i, k, drag * a);
    for (int k = 3; k < 6; ++k)
      resistance_.add_diagonal_entry(i, k, drag * (4.0 / 3.0) * a * a * a);
  }
  double* parts = nullptr;
  if (rhs_parts != nullptr) {
    rhs_parts->assign(18 * static_cast<std::size_t>(n_), 0.0);
    parts = rhs_parts->data();
  }
  dispatch_assemble(x, shear_rate, vel.data(), parts, kt_dt, forced_sticking, cap_history);
  diag_.seconds_assembly += seconds_since(t0);
  if (params_.corrector == CorrectorSolve::kCgJacobi && rhs_parts == nullptr) {
    // Block-Jacobi CG, warm-started from the previous solve (no factor).
    t0 = Clock::now();
    rhs_copy_.assign(vel.begin(), vel.end());
    if (guess.size() == vel.size()) {
      std::copy(guess.begin(), guess.end(), vel.begin());
    } else {
      std::fill(vel.begin(), vel.end(), 0.0);
    }
    auto rep = resistance_.solve_cg_block_jacobi(rhs_copy_, vel, params_.corrector_tolerance,
                                                 params_.jacobi_max_iterations);
    diag_.seconds_solve += seconds_since(t0);
    if (!rep) {
      return rep.error().with_context(
          fmt::format("step {} (strain {:.6g}, time {:.6g})", steps_, strain, time_));
    }
    ++diag_.pcg_solves;
    diag_.pcg_iterations += static_cast<std::uint64_t>(rep->iterations);
    if (rep->converged) return check_finite(vel, strain);
    ++diag_.pcg_fallbacks;
    std::copy(rhs_copy_.begin(), rhs_copy_.end(), vel.begin());
  } else if (reuse_factor && resistance_.has_factor()) {
    // PCG on the new matrix, preconditioned by the previous factor (same pattern).
    t0 = Clock::now();
    rhs_copy_.assign(vel.begin(), vel.end());
    std::fill(vel.begin(), vel.end(), 0.0);
    auto rep = resistance_.solve_pcg(rhs_copy_, vel, params_.corrector_tolerance,
                                     params_.corrector_max_iterations);
    diag_.seconds_solve += seconds_since(t0);
    SHEARREV_RETURN_IF_ERROR(rep);
    ++diag_.pcg_solves;
    diag_.pcg_iterations += static_cast<std::uint64_t>(rep->iterations);
    last_pcg_iterations_ = rep->iterations;
    if (rep->converged) return check_finite(vel, strain);
    ++diag_.pcg_fallbacks;
    std::copy(rhs_copy_.begin(), rhs_copy_.end(), vel.begin());
  }
  t0 = Clock::now();
  Status st = resistance_.factorize();
  last_pcg_iterations_ = 0;
  if (params_.corrector == CorrectorSolve::kPcgReuse) {
    factor_pos_.assign(x.begin(), x.end());
    factor_strain_ = strain;
    factor_sticking_ = sticking_;
    factor_kt_dt_ = assembled_kt_dt_;
  }
  diag_.seconds_factorize += seconds_since(t0);
  ++diag_.factorizations;
  if (!st) {
    return st.error().with_context(
        fmt::format("step {} (strain {:.6g}, time {:.6g})", steps_, strain, time_));
  }
  t0 = Clock::now();
  SHEARREV_RETURN_IF_ERROR(resistance_.solve(vel));
  diag_.seconds_solve += seconds_since(t0);
  return check_finite(vel, strain);
}

Status Simulation::check_finite(std::span<const double> vel, double strain) const {
  for (std::size_t k = 0; k < vel.size(); ++k) {
    if (!std::isfinite(vel[k])) {
      return make_error(ErrorCode::kNumerical,
                        "step {} (strain {:.6g}): non-finite velocity of particle {}", steps_,
                        strain, k / 6);
    }
  }
  return Status::ok();
}

double Simulation::contact_kinematics(std::span<const Vec3> x, double shear_rate,
                                      std::span<const double> vel) {
  slip_.assign(pairs_.size(), Vec3{});
  touching_.assign(pairs_.size(), 0);
  double vmax = 0.0;
  // PairReach{} visits the pairs in_history_contact.
  for_each_pair(pairs_, box_, x, radii_, PairReach{},
                [&](std::size_t p, int i, int j, const PairGeometry& g) {
                  const PairKinematics k =
                      pair_kinematics(g, translational(vel, i), rotational(vel, i),
                                      translational(vel, j), rotational(vel, j), shear_rate);
                  slip_[p] = k.v_t;
                  touching_[p] = 1;
                  vmax = std::max(vmax, norm(k.v_t));
                });
  return vmax;
}

void Simulation::advance_tangential(double dt) {
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    xi_t_[p] = touching_[p] != 0 ? xi_t_[p] + dt * slip_[p] : Vec3{};
  }
}

template <class Friction>
void Simulation::cap_tangential(const Friction& law, std::span<const Vec3> x, double kn) {
  const NormalContactLaw spring{{.stiffness = kn}};
  const double kt = kn * params_.tangential_stiffness_ratio;
  // PairReach{} visits the pairs in_history_contact.
  for_each_pair(
      pairs_, box_, x, radii_, PairReach{},
      [&](std::size_t p, int /*i*/, int /*j*/, const PairGeometry& g) {
        apply_friction_law(law, spring.evaluate(g), kt * g.abar, g.n, xi_t_[p]);
      },
      [&](std::size_t p) { xi_t_[p] = {}; });
}

// ------------------------------------------------------------------------------------------
// Time step
// ------------------------------------------------------------------------------------------
Status Simulation::step(double shear_rate, double max_strain_step, StressSample* sample) {
  if (!(shear_rate != 0.0) || !std::isfinite(shear_rate)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "step: shear rate must be finite and nonzero (got {})", shear_rate);
  }
  const double rate = std::abs(shear_rate);
  // Verlet criterion: pair separations change by at most 2 max|non-affine displacement| plus
  // the affine change |strain travelled| * reach.
  double max_na = 0.0;
  for (const Vec3& d : nonaffine_) max_na = std::max(max_na, dot(d, d));
  double a_max = 0.0;
  for (double a : radii_) a_max = std::max(a_max, a);
  const double reach = criterion_.cutoff(a_max, a_max);
  if (2.0 * std::sqrt(max_na) + strain_travel_ * reach > 0.9 * params_.verlet_skin) {
    rebuild_list(pos_, box_.strain(), contact_history());
  }
  const double strain0 = box_.strain();
  // Implicit tangential springs: the predictor is solved for a guessed step (1.25 x the last
  // one, within the step's bounds); the step actually taken is never longer (theta >= 1).
  const double dt_guess = step_guess(rate);
  const double kt = normal_stiffness(shear_rate) * params_.tangential_stiffness_ratio;
  const bool implicit = params_.tangential_springs == TangentialSprings::kImplicit &&
                        params_.friction != FrictionModel::kNone;
  // Predictor (kPcgReuse: PCG with an earlier step's factor while it stays a good
  // preconditioner; a stress sample needs a fresh factor for its back-substitutions).
  const bool reuse_predictor = params_.corrector == CorrectorSolve::kPcgReuse &&
                               sample == nullptr &&
                               last_pcg_iterations_ <= params_.refactor_iterations;
  SHEARREV_RETURN_IF_ERROR(solve_velocities(pos_, strain0, shear_rate, v0_,
                                            sample != nullptr ? &rhs_parts_ : nullptr,
                                            reuse_predictor, v1_, implicit ? kt * dt_guess : 0.0));
  if (sample != nullptr) {
    const auto t0 = Clock::now();
    *sample = compute_stress(shear_rate, v0_, rhs_parts_);
    diag_.seconds_stress += seconds_since(t0);
  }
  double vmax = 0.0;
  for (int i = 0; i < n_; ++i) vmax = std::max(vmax, norm(translational(v0_, i)));
  // The touching pairs' slip velocities (the step bound, then the tangential springs).
  const bool friction = params_.friction != FrictionModel::kNone;
  auto t0 = Clock::now();
  const double vslide = friction ? contact_kinematics(pos_, shear_rate, v0_) : 0.0;
  diag_.seconds_forces += seconds_since(t0);
  double dt = params_.max_displacement / std::max({vmax, vslide, rate});
  dt = std::min(dt, params_.dt_max / rate);
  if (dt * rate < params_.dt_min) {
    return make_error(ErrorCode::kNumerical,
                      "step {} (strain {:.6g}): time step collapsed to {:.3g} strain < dt_min = "
                      "{:.3g} (max non-affine velocity {:.3g}, sliding velocity {:.3g}); the "
                      "contacts are too stiff or the overlaps ran away",
                      steps_, strain0, dt * rate, params_.dt_min, vmax, vslide);
  }
  dt = std::min(dt, max_strain_step / rate);
  if (implicit) dt = std::min(dt, dt_guess);
  for (int i = 0; i < n_; ++i) {
    const Vec3 u = translational(v0_, i) + Vec3{shear_rate * pos_[i].z, 0.0, 0.0};
    pos1_[i] = pos_[i] + dt * u;
  }
  const double strain1 = strain0 + shear_rate * dt;
  const double kn = normal_stiffness(shear_rate);
  t0 = Clock::now();
  if (friction) advance_tangential(dt);
  diag_.seconds_forces += seconds_since(t0);
  // Corrector: its assembly caps the advanced springs at the predicted positions first.
  SHEARREV_RETURN_IF_ERROR(solve_velocities(pos1_, strain1, shear_rate, v1_, nullptr,
                                            params_.corrector != CorrectorSolve::kFactorize, v0_,
                                            implicit ? kt * dt_guess : 0.0, nullptr, friction));
  for (int i = 0; i < n_; ++i) {
    const Vec3 u0 = translational(v0_, i);
    const Vec3 u1 = translational(v1_, i);
    const Vec3 affine0{shear_rate * pos_[i].z, 0.0, 0.0};
    const Vec3 affine1{shear_rate * pos1_[i].z, 0.0, 0.0};
    const Vec3 na = (0.5 * dt) * (u0 + u1);
    pos_[i] = pos_[i] + na + (0.5 * dt) * (affine0 + affine1);
    nonaffine_[i] = nonaffine_[i] + na;
  }
  box_.set_strain(strain1);
  for (auto& p : pos_) p = box_.wrap(p);
  t0 = Clock::now();
  visit_friction(params_, [&](const auto& law) {
    if constexpr (std::decay_t<decltype(law)>::kHasTangential) cap_tangential(law, pos_, kn);
  });
  diag_.seconds_forces += seconds_since(t0);
  strain_travel_ += rate * dt;
  time_ += dt;
  last_dt_ = dt;
  ++steps_;
  ++diag_.steps;
  const double dts = dt * rate;
  diag_.min_dt = diag_.steps == 1 ? dts : std::min(diag_.min_dt, dts);
  diag_.max_dt = std::max(diag_.max_dt, dts);
  return Status::ok();
}

Expected<std::vector<double>> Simulation::velocities(double shear_rate) {
  std::vector<double> v(6 * static_cast<std::size_t>(n_));
  SHEARREV_RETURN_IF_ERROR(solve_velocities(pos_, box_.strain(), shear_rate, v, nullptr));
  return v;
}

Expected<StressSample> Simulation::measure(double shear_rate) {
  // With implicit springs, measured as a step would measure it (the same end-of-step springs).
  const double kt_dt = params_.tangential_springs == TangentialSprings::kImplicit &&
                               params_.friction != FrictionModel::kNone && shear_rate != 0.0
                           ? normal_stiffness(shear_rate) * params_.tangential_stiffness_ratio *
                                 step_guess(std::abs(shear_rate))
                           : 0.0;
  SHEARREV_RETURN_IF_ERROR(
      solve_velocities(pos_, box_.strain(), shear_rate, v0_, &rhs_parts_, false, {}, kt_dt));
  return compute_stress(shear_rate, v0_, rhs_parts_);
}

double Simulation::step_guess(double rate) const {
  // The bound of every step, halved until it is just above 1.25 x the last step: kt dt then
  // changes by factors of 2 only, now and then, so the matrix stays close to the factor that
  // preconditions it (kPcgReuse), and theta = dt_guess/dt stays in about [1.25, 2.5].
  const double bound = std::min(params_.max_displacement, params_.dt_max) / rate;
  const double target = 1.25 * last_dt_;
  if (!(target > 0.0) || target >= bound) return bound;
  const double halvings = std::floor(std::log2(bound / target));
  return std::ldexp(bound, -static_cast<int>(halvings));
}

// ------------------------------------------------------------------------------------------
// Stress
// ------------------------------------------------------------------------------------------
namespace {

// The velocities that each source of the right-hand side drives, for the by-source stress:
// E_inf (the imposed flow), the contact forces and the repulsion (empty without repulsion).
struct SourceVelocities {
  std::vector<double> strain, contact, repulsion;
};

// Step 1 of compute_stress: V_E and V_contact by back-substitution with the current factor;
// V_repulsion by its own back-substitution (not as the remainder vel - V_E - V_contact), so that
// the by-source parts adding up to the total checks the solve's linearity and that the three
// right-hand sides are the whole of it.
SourceVelocities source_velocities(ResistanceSystem& resistance,
                                   const std::vector<double>& rhs_parts, std::size_t dim,
                                   bool repulsion) {
  const auto part = [&](std::size_t k) {
    return rhs_parts.begin() + static_cast<std::ptrdiff_t>(k * dim);
  };
  SourceVelocities v{.strain = std::vector<double>(part(0), part(1)),
                     .contact = std::vector<double>(part(1), part(2)),
                     .repulsion = std::vector<double>(dim, 0.0)};
  Status st = resistance.solve(v.strain);
  SHEARREV_CHECK(st.is_ok(), "back-substitution with an existing factor failed");
  st = resistance.solve(v.contact);
  SHEARREV_CHECK(st.is_ok(), "back-substitution with an existing factor failed");
  if (repulsion) {
    v.repulsion.assign(part(2), part(3));
    st = resistance.solve(v.repulsion);
    SHEARREV_CHECK(st.is_ok(), "back-substitution with an existing factor failed");
  }
  return v;
}

// What the pair walk of compute_stress counts besides the stress tensors.
struct PairTallies {
  int contacts = 0;
  int frictional = 0;
  double overlap_sum = 0.0;
  double dashpot_xz = 0.0;  ///< xz stress of the touching pairs' dashpots
};

// Step 2a, one pair inside the lubrication cutoff: its dissipation, and its lubrication stress
// by type (all hydrodynamic) and by source. Called from the pair walk (one call site: inlined).
void add_lubrication_stress(const LubricationLaw& lub, const SimulationParams& params,
                            const PairGeometry& g, int i, int j, double shear_rate, double inv_v,
                            std::span<const double> vel, const SourceVelocities& sources,
                            StressSample& s, PairTallies& tally) {
  const Vec3& r = g.r;
  const bool touching = g.gap < 0.0;
  const PairResistance rb = lub.evaluate(g);
  const Vec3 er = strain_rate_times(shear_rate, r);
  auto force_from = [&](std::span<const double> v, bool add_affine, double* fi, double* fj) {
    double wi[6] = {0, 0, 0, 0, 0, 0};
    double wj[6] = {0, 0, 0, 0, 0, 0};
    if (!v.empty()) {
      for (int k = 0; k < 6; ++k) {
        wi[k] = v[6 * i + k];
        wj[k] = v[6 * j + k];
      }
    }
    if (add_affine) {
      wj[0] += er.x;
      wj[1] += er.y;
      wj[2] += er.z;
    }
    pair_resistive_force(rb, wi, wj, fi, fj);
    double diss = 0.0;
    for (int k = 0; k < 6; ++k) diss -= fi[k] * wi[k] + fj[k] * wj[k];
    return diss;
  };
  // Lever arms of the stress (LubricationStress): the virial's is |r| for both parts; the
  // explicit stresslet's is a_i + a_j, i.e. the virial times (a_i + a_j)/|r| for the part
  // driven by the particle velocities and its square for the part driven by E_inf
  // (tests/sim/stresslet_test.cpp). A touching pair's dashpot is a contact force,
  // measured by its virial in both (LF_DEM's xF of the dashpot).
  const double lever = params.lubrication_stress == LubricationStress::kStresslet && !touching
                           ? (g.ai + g.aj) / g.distance
                           : 1.0;
  double fi[6], fj[6];
  double fai[6], faj[6];
  force_from({}, true, fai, faj);
  const SymTensor from_strain = (lever * lever) * virial(r, {fai[0], fai[1], fai[2]}, inv_v);
  auto stress_of = [&](std::span<const double> v, bool with_strain) {
    force_from(v, false, fi, fj);
    SymTensor t = lever * virial(r, {fi[0], fi[1], fi[2]}, inv_v);
    if (with_strain) t += from_strain;
    return t;
  };
  s.dissipation += force_from(vel, true, fi, fj);
  // By type, every rate-proportional pair resistance is hydrodynamic, the dashpots of
  // touching pairs (their lubrication at h = 0) included; eta_contact_dashpot is that
  // part.
  const SymTensor total = stress_of(vel, true);
  s.by_type.hydrodynamic += total;
  if (touching) tally.dashpot_xz += total.xz;
  s.by_source.hydrodynamic += stress_of(sources.strain, true);
  s.by_source.contact += stress_of(sources.contact, false);
  if (params.repulsion) s.by_source.repulsion += stress_of(sources.repulsion, false);
}

// Step 3: the one-body drag's dissipation, particle by particle into `dissipation`.
void add_drag_dissipation(std::span<const double> vel, const std::vector<double>& radii, int n,
                          double drag, double& dissipation) {
  for (int i = 0; i < n; ++i) {
    const double a = radii[i];
    const Vec3 u = translational(vel, i);
    const Vec3 w = rotational(vel, i);
    dissipation += drag * (a * dot(u, u) + (4.0 / 3.0) * a * a * a * dot(w, w));
  }
}

// Step 4: the solvent's part, the totals, the viscosities (in units of eta0), normal stress
// differences, power input, pressure and the contact statistics of n particles.
void finish_stress_sample(double shear_rate, double volume, int n, const PairTallies& tally,
                          StressSample& s) {
  const SymTensor particles = s.by_type.total();
  s.power_input = volume * shear_rate * particles.xz;
  s.particle_pressure = -particles.trace() / 3.0;
  // Solvent: 2 eta0 E_inf = gammadot/(6 pi) (e_x e_z + e_z e_x) in F/a^2.
  const double solvent = shear_rate / kSixPi;
  s.by_type.hydrodynamic.xz += solvent;
  s.by_source.hydrodynamic.xz += solvent;
  s.total = s.by_type.total();
  const double to_eta = kSixPi / shear_rate;
  s.eta_r = s.total.xz * to_eta;
  s.eta_hydro = s.by_type.hydrodynamic.xz * to_eta;
  s.eta_contact = s.by_type.contact.xz * to_eta;
  s.eta_repulsion = s.by_type.repulsion.xz * to_eta;
  s.eta_contact_dashpot = tally.dashpot_xz * to_eta;
  s.eta_hydro_source = s.by_source.hydrodynamic.xz * to_eta;
  s.eta_contact_source = s.by_source.contact.xz * to_eta;
  s.eta_repulsion_source = s.by_source.repulsion.xz * to_eta;
  s.stress_reduced = s.total.xz;
  s.n1 = s.total.xx - s.total.zz;
  s.n2 = s.total.zz - s.total.yy;
  s.contact_number = 2.0 * tally.contacts / n;
  s.frictional_contact_number = 2.0 * tally.frictional / n;
  s.mean_overlap = tally.contacts > 0 ? tally.overlap_sum / tally.contacts : 0.0;
}

}  // namespace

StressSample Simulation::compute_stress(double shear_rate, std::span<const double> vel,
                                        const std::vector<double>& rhs_parts) {
  const std::size_t dim = 6 * static_cast<std::size_t>(n_);
  const SourceVelocities sources =
      source_velocities(resistance_, rhs_parts, dim, params_.repulsion);

  const LubricationLaw lub = make_lubrication(params_);
  const double kn = normal_stiffness(shear_rate);
  const NormalContactLaw spring{{.stiffness = kn}};
  const TangentialSpringLaw tangential{{.stiffness = kn * params_.tangential_stiffness_ratio}};
  const RepulsionLaw rep{
      {.amplitude = params_.repulsive_force, .debye_length = params_.debye_length}};
  const double inv_v = 1.0 / box_.volume();
  const double cutoff = params_.lubrication_cutoff;
  const PairReach reach{.per_abar = cutoff,
                        .beyond_contact = params_.repulsion ? rep.range() : 0.0};
  StressSample s;
  s.strain = box_.strain();
  s.time = time_;
  s.shear_rate = shear_rate;
  PairTallies tally;
  // Step 2: the same evaluators as the assembly (pair_forces.hpp) on the same pair walk.
  visit_friction(params_, [&](const auto& law) {
    using Friction = std::decay_t<decltype(law)>;
    for_each_pair(
        pairs_, box_, pos_, radii_, reach, [&](std::size_t p, int i, int j, const PairGeometry& g) {
          const Vec3& r = g.r;
          const bool touching = g.gap < 0.0;
          if (g.reduced_gap < cutoff) {
            add_lubrication_stress(lub, params_, g, i, j, shear_rate, inv_v, vel, sources, s,
                                   tally);
          }
          const PairKinematics k =
              pair_kinematics(g, translational(vel, i), rotational(vel, i), translational(vel, j),
                              rotational(vel, j), shear_rate);
          if (touching) {
            ++tally.contacts;
            const double overlap = -g.reduced_gap;
            tally.overlap_sum += overlap;
            s.max_overlap = std::max(s.max_overlap, overlap);
            // The force the assembly applied (contact_force), plus with implicit springs the
            // end-of-step growth the velocities were solved with.
            const ContactForce c = contact_force<Friction>(spring, tangential, g, xi_t_[p]);
            Vec3 fi = c.normal;
            if constexpr (Friction::kHasTangential) {
              Vec3 ft = c.tangential;
              if (p < sticking_.size() && sticking_[p] != 0) {
                ft = ft + TangentialSpringLaw::implicit_growth(g, assembled_kt_dt_, k.v_t);
              }
              fi = fi + ft;
            }
            if (law.frictional(c.fn)) ++tally.frictional;
            const SymTensor t = virial(r, fi, inv_v);
            s.by_type.contact += t;
            s.by_source.contact += t;
            s.elastic_power += dot(fi, k.v);
          }
          if (params_.repulsion) {
            const double fr = rep.evaluate(g);
            if (fr > 0.0) {
              const Vec3 fi = (-fr) * g.n;
              const SymTensor t = virial(r, fi, inv_v);
              s.by_type.repulsion += t;
              s.by_source.repulsion += t;
              s.elastic_power += dot(fi, k.du);
            }
          }
        });
  });
  add_drag_dissipation(vel, radii_, n_, params_.drag_coefficient, s.dissipation);
  finish_stress_sample(shear_rate, box_.volume(), n_, tally, s);
  diag_.max_overlap = std::max(diag_.max_overlap, s.max_overlap);
  return s;
}

}  // namespace shearrev::sim
