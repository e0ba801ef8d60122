// Simulator studies that print tables rather than Google Benchmark rows (issue 3 §5): one-step
// breakdown, scaling with N, and the run-time-against-error curve. All times are PROCESS CPU
// seconds (getrusage-equivalent clock_gettime(CLOCK_PROCESS_CPUTIME_ID)), never wall time:
// the machine is shared.
//
//   bench_sim_study breakdown [key=value ...]   one configuration, phases per step
//   bench_sim_study scaling   [key=value ...]   N = 250, 500, 1000, 2000 (n=...), fitted exponent
//   bench_sim_study error     [key=value ...]   steady eta_r vs disp_max and N
//   bench_sim_study iterative [key=value ...]   Eigen CG with incomplete-Cholesky / diagonal
//                                               preconditioners on the real resistance matrix
//   bench_sim_study paired    [key=value ...]   time-step bias of eta_r vs disp_max against a
//                                               converged reference, by paired windows
//
// keys: n, phi, rate, eq (pre-shear strain), strain (measured strain), disp, solver
// (cholmod|cholmod_simplicial|eigen_llt|eigen_ldlt), ordering (auto|amd|metis|nesdis), corrector
// (factorize|pcg|pcg_reuse|cg_jacobi), skin, seed, friction (clm|coulomb|none), n and rate
// (comma-separated lists), disp_list, threads; paired: ref (reference disp_max), windows, window
// (strain), interval (output strain).
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "signal/statistics.hpp"
#include "sim/protocol.hpp"
#include "sim/simulation.hpp"

namespace shearrev::sim {
namespace {

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

using Options = std::map<std::string, std::string>;

double num(const Options& o, const std::string& k, double def) {
  auto it = o.find(k);
  return it == o.end() ? def : std::stod(it->second);
}
std::string str(const Options& o, const std::string& k, const std::string& def) {
  auto it = o.find(k);
  return it == o.end() ? def : it->second;
}
std::vector<double> list(const Options& o, const std::string& k, std::vector<double> def) {
  auto it = o.find(k);
  if (it == o.end()) return def;
  std::vector<double> out;
  std::size_t pos = 0;
  const std::string& s = it->second;
  while (pos < s.size()) {
    const std::size_t c = s.find(',', pos);
    out.push_back(std::stod(s.substr(pos, c == std::string::npos ? std::string::npos : c - pos)));
    if (c == std::string::npos) break;
    pos = c + 1;
  }
  return out;
}

SimulationParams make_params(const Options& o) {
  SimulationParams p;
  p.n_particles = static_cast<int>(num(o, "n", 500));
  p.volume_fraction = num(o, "phi", 0.51);
  p.friction = parse_friction_model(str(o, "friction", "clm")).value();
  p.friction_coefficient = 1.0;
  p.normal_stiffness = num(o, "kn", 1e4);
  p.max_displacement = num(o, "disp", 2e-3);
  p.verlet_skin = num(o, "skin", p.verlet_skin);
  p.seed = static_cast<std::uint64_t>(num(o, "seed", 1));
  p.solver = parse_linear_solver(str(o, "solver", std::string(to_string(p.solver)))).value();
  p.ordering = parse_ordering(str(o, "ordering", std::string(to_string(p.ordering)))).value();
  p.corrector = parse_corrector(str(o, "corrector", std::string(to_string(p.corrector)))).value();
  p.threads = static_cast<int>(num(o, "threads", 1));
  return p;
}

std::uint64_t d_pcg(const Simulation& sim, const SimulationDiagnostics& d0, int which) {
  const auto& d = sim.diagnostics();
  if (which == 0) return d.pcg_solves - d0.pcg_solves;
  if (which == 1) return d.pcg_iterations - d0.pcg_iterations;
  return d.pcg_fallbacks - d0.pcg_fallbacks;
}

struct Breakdown {
  double steps = 0, strain = 0, cpu = 0, wall = 0;
  SimulationDiagnostics d;
  std::size_t nnz = 0, pairs = 0;
  double lnz = 0, flops = 0, analysis = 0;
};

/// Pre-shears `eq` strain (not timed, always with the fast kPcgReuse strategy), restarts with
/// the params under test, then times `strain` of steady shear with an output (stress sample)
/// every 0.05 strain as a production run would.
Breakdown run_breakdown(const SimulationParams& p, double rate, double eq, double strain) {
  auto state = make_random_packing(p);
  if (!state) throw std::runtime_error(state.error().message);
  SimulationParams fast = p;
  fast.corrector = CorrectorSolve::kPcgReuse;
  auto created = Simulation::create(fast, std::move(state.value()));
  if (!created) throw std::runtime_error(created.error().message);
  Simulation sim = std::move(created.value());
  auto shear = [&](double amount, bool sample) {
    const double start = sim.box().strain();
    double next_out = 0.05;
    StressSample s;
    while (sim.box().strain() - start < amount - 1e-12) {
      const double done = sim.box().strain() - start;
      const bool out = sample && done >= next_out - 1e-12;
      if (out) next_out += 0.05;
      Status st = sim.step(rate, amount - done, out ? &s : nullptr);
      if (!st) throw std::runtime_error(st.error().message);
    }
  };
  shear(eq, false);
  {
    auto timed = Simulation::create(p, sim.state());
    if (!timed) throw std::runtime_error(timed.error().message);
    sim = std::move(timed.value());
  }
  Breakdown b;
  const SimulationDiagnostics d0 = sim.diagnostics();
  const double a0 = sim.resistance().analysis_seconds();
  const double c0 = cpu_now();
  const auto w0 = std::chrono::steady_clock::now();
  shear(strain, true);
  b.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  b.analysis = sim.resistance().analysis_seconds() - a0;
  b.lnz = sim.resistance().factor_nonzeros();
  b.flops = sim.resistance().factor_flops();
  b.d.pcg_solves = d_pcg(sim, d0, 0);
  b.d.pcg_iterations = d_pcg(sim, d0, 1);
  b.d.pcg_fallbacks = d_pcg(sim, d0, 2);
  b.cpu = cpu_now() - c0;
  const SimulationDiagnostics& d = sim.diagnostics();
  b.steps = static_cast<double>(d.steps - d0.steps);
  b.strain = strain;
  b.d.seconds_neighbors = d.seconds_neighbors - d0.seconds_neighbors;
  b.d.seconds_assembly = d.seconds_assembly - d0.seconds_assembly;
  b.d.seconds_factorize = d.seconds_factorize - d0.seconds_factorize;
  b.d.seconds_solve = d.seconds_solve - d0.seconds_solve;
  b.d.seconds_forces = d.seconds_forces - d0.seconds_forces;
  b.d.seconds_stress = d.seconds_stress - d0.seconds_stress;
  b.d.list_rebuilds = d.list_rebuilds - d0.list_rebuilds;
  b.d.factorizations = d.factorizations - d0.factorizations;
  b.d.max_overlap = d.max_overlap;
  b.nnz = sim.resistance().nonzeros();
  b.pairs = sim.pairs().size();
  return b;
}

void print_breakdown_header() {
  fmt::print(
      "{:>5} {:>6} {:>7} {:>8} {:>8} {:>9} {:>9} | ms/step: {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} "
      "{:>6} | {:>7} {:>8} {:>5} {:>7} {:>8} {:>8} {:>6} {:>5} {:>8}\n",
      "N", "rate", "disp", "steps", "st/str", "cpu_s", "cpu_s/str", "total", "neigh", "assem",
      "factor", "solve", "forces", "stress", "rebuild", "nnz", "facts", "analys", "L_nnz", "Mflop",
      "pcg_it", "fallb", "wall_ms");
}
void print_breakdown(const SimulationParams& p, double rate, const Breakdown& b) {
  const double ms = 1e3 / b.steps;
  const auto& d = b.d;
  fmt::print(
      "{:>5} {:>6.3g} {:>7.2g} {:>8.0f} {:>8.0f} {:>9.2f} {:>9.1f} |          {:>6.2f} {:>6.2f} "
      "{:>6.2f} {:>6.2f} {:>6.2f} {:>6.2f} {:>6.2f} | {:>7} {:>8} {:>5.2f} {:>7.2f} {:>8.0f} "
      "{:>8.1f} {:>6.2f} {:>5} {:>8.2f}\n",
      p.n_particles, rate, p.max_displacement, b.steps, b.steps / b.strain, b.cpu, b.cpu / b.strain,
      b.cpu * ms, d.seconds_neighbors * ms, d.seconds_assembly * ms, d.seconds_factorize * ms,
      d.seconds_solve * ms, d.seconds_forces * ms, d.seconds_stress * ms, d.list_rebuilds, b.nnz,
      static_cast<double>(d.factorizations) / b.steps, b.analysis * ms, b.lnz, b.flops * 1e-6,
      d.pcg_solves > 0 ? static_cast<double>(d.pcg_iterations) / d.pcg_solves : 0.0,
      d.pcg_fallbacks, b.wall * ms);
  std::fflush(stdout);
}

/// True when the timed runs keep a Cholesky factor between outputs (its fill is reported).
bool is_cholmod_factor_used(const SimulationParams& p) {
  return p.corrector != CorrectorSolve::kCgJacobi;
}

int breakdown(const Options& o) {
  const SimulationParams p = make_params(o);
  fmt::print(
      "# breakdown: phi {} CLM mu 1 kn {} (rate-scaled), solver {}, ordering {}, corrector "
      "{}, skin {}; pre-shear {} strain untimed, then {} strain timed (process CPU s)\n",
      p.volume_fraction, p.normal_stiffness, to_string(p.solver), to_string(p.ordering),
      to_string(p.corrector), p.verlet_skin, num(o, "eq", 0.5), num(o, "strain", 0.1));
  print_breakdown_header();
  for (double rate : list(o, "rate", {0.1})) {
    std::vector<double> log_n, log_ms, log_lnz;
    for (double n : list(o, "n", {500})) {
      SimulationParams q = p;
      q.n_particles = static_cast<int>(n);
      const Breakdown b = run_breakdown(q, rate, num(o, "eq", 0.5), num(o, "strain", 0.1));
      print_breakdown(q, rate, b);
      log_n.push_back(std::log(n));
      log_ms.push_back(std::log(b.cpu / b.steps));
      log_lnz.push_back(std::log(std::max(b.lnz, 1.0)));
    }
    if (log_n.size() >= 2) {
      // Least-squares slope of log(cost) against log(N): the scaling exponent.
      auto slope = [&](const std::vector<double>& y) {
        double mx = 0, my = 0;
        for (std::size_t k = 0; k < y.size(); ++k) mx += log_n[k], my += y[k];
        mx /= static_cast<double>(y.size());
        my /= static_cast<double>(y.size());
        double sxy = 0, sxx = 0;
        for (std::size_t k = 0; k < y.size(); ++k) {
          sxy += (log_n[k] - mx) * (y[k] - my);
          sxx += (log_n[k] - mx) * (log_n[k] - mx);
        }
        return sxy / sxx;
      };
      fmt::print("# rate {}: CPU per step grows as N^{:.2f}", rate, slope(log_ms));
      if (is_cholmod_factor_used(p)) fmt::print(", nnz(L) as N^{:.2f}", slope(log_lnz));
      fmt::print("\n");
    }
  }
  return 0;
}

int error_curve(const Options& o) {
  // Steady eta_r (block average, 5 blocks over `strain` after `eq`) for each (N, disp_max).
  const SimulationParams base = make_params(o);
  const double rate = num(o, "rate", 0.74);
  fmt::print("# error curve: phi {} {} rate {} eq {} strain {} seeds {}\n", base.volume_fraction,
             to_string(base.friction), rate, num(o, "eq", 1.0), num(o, "strain", 2.0),
             num(o, "seeds", 1));
  fmt::print("{:>5} {:>8} {:>5} {:>9} {:>9} {:>9} {:>9}\n", "N", "disp", "seed", "eta_r", "stderr",
             "cpu_s", "cpu_s/str");
  for (double n : list(o, "n", {60})) {
    for (double disp : list(o, "disp", {4e-3, 2e-3, 1e-3})) {
      for (int seed = 1; seed <= static_cast<int>(num(o, "seeds", 1)); ++seed) {
        SimulationParams p = base;
        p.n_particles = static_cast<int>(n);
        p.max_displacement = disp;
        p.seed = static_cast<std::uint64_t>(seed);
        ProtocolParams q;
        q.protocol = Protocol::kSteady;
        q.shear_rate = rate;
        q.strain = num(o, "strain", 2.0);
        q.equilibration_strain = num(o, "eq", 1.0);
        q.output_interval = 0.05;
        q.blocks = static_cast<int>(num(o, "blocks", 5));
        const double c0 = cpu_now();
        auto r = run_protocol(p, q);
        const double cpu = cpu_now() - c0;
        if (!r) {
          fmt::print("{:>5} {:>8.2g} {:>5} failed: {}\n", p.n_particles, disp, seed,
                     r.error().message);
          continue;
        }
        const auto& s = r->steady.front();
        fmt::print("{:>5} {:>8.2g} {:>5} {:>9.3f} {:>9.3f} {:>9.1f} {:>9.1f}\n", p.n_particles,
                   disp, seed, s.eta_r, s.eta_r_stderr, cpu,
                   cpu / (q.strain + q.equilibration_strain));
        std::fflush(stdout);
      }
    }
  }
  return 0;
}

double window_mean_eta(Simulation& sim, double rate, double strain, double interval) {
  auto eta = mean_viscosity_over(sim, rate, strain, interval);
  if (!eta) throw std::runtime_error(eta.error().message);
  return *eta;
}

/// A random packing of `p` sheared for `eq` strain at `rate` (no stress samples).
Simulation make_sheared(const SimulationParams& p, double rate, double eq) {
  auto packing = make_random_packing(p);
  if (!packing) throw std::runtime_error(packing.error().message);
  auto created = Simulation::create(p, std::move(packing.value()));
  if (!created) throw std::runtime_error(created.error().message);
  Simulation sim = std::move(created.value());
  window_mean_eta(sim, rate, eq, 1e9);
  return sim;
}

int iterative(const Options& o) {
  // Could an O(N) preconditioner make a step linear in N? After `eq` strain of pre-shear the
  // resistance matrix of the current state is solved to the corrector tolerance by Eigen's CG
  // with (a) its incomplete Cholesky (IncompleteCholesky<double>, default fill) and (b) the
  // diagonal, against the direct path of a fresh run (direct_ms: assembly, symbolic analysis,
  // CHOLMOD factorisation and solve); process CPU seconds; *_err: max |x - x_direct| / max |x|.
  const SimulationParams base = make_params(o);
  const double rate = num(o, "rate", 0.74);
  const double tol = num(o, "tol", 1e-6);
  const int max_it = static_cast<int>(num(o, "max_it", 5000));
  fmt::print("# iterative solvers on the resistance matrix: phi {} {} rate {} eq {} tol {}\n",
             base.volume_fraction, to_string(base.friction), rate, num(o, "eq", 0.3), tol);
  fmt::print("{:>5} {:>8} {:>9} | {:>10} | {:>8} {:>10} {:>10} {:>8} | {:>8} {:>10} {:>8}\n", "N",
             "nnz(R)", "nnz(L)", "direct_ms", "ic_iter", "ic_setup_ms", "ic_solve_ms", "ic_err",
             "jac_iter", "jac_ms", "jac_err");
  for (double n : list(o, "n", {250, 500, 1000, 2000})) {
    SimulationParams p = base;
    p.n_particles = static_cast<int>(n);
    Simulation sim = make_sheared(p, rate, num(o, "eq", 0.3));
    {
      SimulationParams direct = p;
      direct.corrector = CorrectorSolve::kFactorize;
      auto fresh = Simulation::create(direct, sim.state());
      if (!fresh) throw std::runtime_error(fresh.error().message);
      sim = std::move(fresh.value());
    }
    const double c0 = cpu_now();
    auto v = sim.velocities(rate);  // assembly + CHOLMOD factorisation + solve
    const double direct_s = cpu_now() - c0;
    if (!v) throw std::runtime_error(v.error().message);
    const ResistanceSystem& rs = sim.resistance();
    const auto csc = rs.upper_csc();
    const int dim = rs.dimension();
    Eigen::SparseMatrix<double> upper(dim, dim);
    {
      std::vector<Eigen::Triplet<double>> t;
      t.reserve(csc.values.size());
      for (int c = 0; c < dim; ++c) {
        for (int k = csc.col_ptr[c]; k < csc.col_ptr[c + 1]; ++k) {
          t.emplace_back(csc.row_index[k], c, csc.values[k]);
        }
      }
      upper.setFromTriplets(t.begin(), t.end());
    }
    const Eigen::SparseMatrix<double> full = upper.selfadjointView<Eigen::Upper>();
    Eigen::VectorXd x_true = Eigen::Map<const Eigen::VectorXd>(v->data(), dim);
    const Eigen::VectorXd b = full * x_true;
    // One CG run: iterations (-1: not converged), setup and solve ms, max relative error.
    struct CgRun {
      long iterations;
      double setup_ms, solve_ms, error;
    };
    auto run_cg = [&](auto& cg) {
      cg.setTolerance(tol);
      cg.setMaxIterations(max_it);
      const double t0 = cpu_now();
      cg.compute(full);
      const double t1 = cpu_now();
      const Eigen::VectorXd x = cg.solve(b);
      const double t2 = cpu_now();
      return CgRun{cg.info() == Eigen::Success ? static_cast<long>(cg.iterations()) : -1L,
                   1e3 * (t1 - t0), 1e3 * (t2 - t1),
                   (x - x_true).cwiseAbs().maxCoeff() / x_true.cwiseAbs().maxCoeff()};
    };
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper,
                             Eigen::IncompleteCholesky<double>>
        ic_cg;
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> jacobi_cg;
    const CgRun ic = run_cg(ic_cg);
    const CgRun jac = run_cg(jacobi_cg);
    fmt::print(
        "{:>5} {:>8} {:>9.0f} | {:>10.2f} | {:>8} {:>10.2f} {:>10.2f} {:>8.1e} | {:>8} {:>10.2f} "
        "{:>8.1e}\n",
        p.n_particles, full.nonZeros(), rs.factor_nonzeros(), 1e3 * direct_s, ic.iterations,
        ic.setup_ms, ic.solve_ms, ic.error, jac.iterations, jac.solve_ms, jac.error);
    std::fflush(stdout);
  }
  return 0;
}

int paired_curve(const Options& o) {
  // The run-time-against-error curve of the step limit with a converged reference and without
  // the chaos noise: one steady trajectory at the reference disp_max (`ref`) is cut into
  // `windows` consecutive windows of `window` strain (its block averages: steady eta_r and its
  // standard error); from the state at the start of every window each tested disp_max shears
  // the same window. The mean paired difference is that disp_max's bias against the reference,
  // with a standard error from the spread of the differences; CPU seconds per unit strain are
  // measured on the same windows.
  const SimulationParams base = make_params(o);
  const double rate = num(o, "rate", 0.74);
  const double ref = num(o, "ref", 2.5e-4);
  const double window = num(o, "window", 0.4);
  const double interval = num(o, "interval", 0.02);
  const int windows = static_cast<int>(num(o, "windows", 8));
  const std::vector<double> disps = list(o, "disp_list", {4e-3, 2e-3, 1e-3, 5e-4});
  fmt::print(
      "# paired step-limit bias: phi {} {} rate {} eq {} ref disp {}, {} windows of {} strain, "
      "output every {}\n",
      base.volume_fraction, to_string(base.friction), rate, num(o, "eq", 1.0), ref, windows, window,
      interval);
  for (double n : list(o, "n", {100})) {
    SimulationParams p = base;
    p.n_particles = static_cast<int>(n);
    p.max_displacement = ref;
    Simulation reference = make_sheared(p, rate, num(o, "eq", 1.0));
    std::vector<double> blocks;
    std::vector<std::vector<double>> diffs(disps.size());
    std::vector<double> cpu(disps.size(), 0.0);
    double ref_cpu = 0.0;
    for (int k = 0; k < windows; ++k) {
      const SimulationState start = reference.state();
      std::vector<double> tested(disps.size());
      for (std::size_t d = 0; d < disps.size(); ++d) {
        SimulationParams q = p;
        q.max_displacement = disps[d];
        auto sim = Simulation::create(q, start);
        if (!sim) throw std::runtime_error(sim.error().message);
        const double c0 = cpu_now();
        tested[d] = window_mean_eta(sim.value(), rate, window, interval);
        cpu[d] += cpu_now() - c0;
      }
      const double c0 = cpu_now();
      const double eta_ref = window_mean_eta(reference, rate, window, interval);
      ref_cpu += cpu_now() - c0;
      blocks.push_back(eta_ref);
      for (std::size_t d = 0; d < disps.size(); ++d) diffs[d].push_back(tested[d] - eta_ref);
    }
    const signal::BlockAverage steady = signal::fixed_block_average(blocks, windows);
    const double strain = windows * window;
    fmt::print(
        "N {}: reference disp {:.3g}: steady eta_r {:.3f} +- {:.3f} (block stderr), {:.1f} "
        "CPU-s/strain\n",
        p.n_particles, ref, steady.mean, steady.standard_error, ref_cpu / strain);
    fmt::print("{:>5} {:>8} {:>10} {:>9} {:>10} {:>9} {:>10}\n", "N", "disp", "bias", "stderr",
               "rel_bias", "cpu_s/str", "bias/err");
    for (std::size_t d = 0; d < disps.size(); ++d) {
      const signal::BlockAverage b = signal::fixed_block_average(diffs[d], windows);
      fmt::print("{:>5} {:>8.2g} {:>10.3f} {:>9.3f} {:>9.2f}% {:>9.1f} {:>10.2f}\n", p.n_particles,
                 disps[d], b.mean, b.standard_error, 100.0 * b.mean / steady.mean, cpu[d] / strain,
                 b.mean / steady.standard_error);
    }
    std::fflush(stdout);
  }
  return 0;
}
}  // namespace
}  // namespace shearrev::sim

int main(int argc, char** argv) {
  using namespace shearrev::sim;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s breakdown|scaling|error|paired|iterative [key=value ...]\n",
                 argv[0]);
    return 2;
  }
  Options o;
  for (int k = 2; k < argc; ++k) {
    const std::string a = argv[k];
    const auto eq = a.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "bad argument '%s' (expected key=value)\n", argv[k]);
      return 2;
    }
    o[a.substr(0, eq)] = a.substr(eq + 1);
  }
  const std::string mode = argv[1];
  try {
    if (mode == "scaling" && o.count("n") == 0) o["n"] = "250,500,1000,2000";
    if (mode == "breakdown" || mode == "scaling") return breakdown(o);
    if (mode == "error") return error_curve(o);
    if (mode == "paired") return paired_curve(o);
    if (mode == "iterative") return iterative(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "unknown mode '%s'\n", argv[1]);
  return 2;
}
