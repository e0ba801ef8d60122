#include "sim/resistance_system.hpp"

#include <cholmod.h>
#include <dlfcn.h>

#include <Eigen/Cholesky>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>

#include "core/check.hpp"
#include "core/cpu_clock.hpp"
#ifdef SHEARREV_HAVE_OPENMP
#include <omp.h>
#endif

namespace shearrev::sim {

// Why CHOLMOD supernodal (AMD) is the default back end, and why the default step strategy is
// CorrectorSolve::kPcgReuse. Measured with bench_sim_study (process CPU seconds, RelWithDebInfo
// -O2, OpenBLAS pinned to one thread, 2-core machine with load average ~11 from other builds,
// so figures carry ~+-30 % noise; phi = 0.51, CLM, mu = 1, kn = 1e4 rate-scaled, disp_max 2e-3,
// Verlet skin 0.4, after 0.3-0.5 strain of pre-shear):
//
//   N = 250, gammadot = 0.1, two factorisations per step (factorize corrector), ms per step:
//     CHOLMOD supernodal AMD 43 (factor 41.5) | METIS 59 (57) | NESDIS 47 (45)
//     CHOLMOD simplicial 117 (115)            | Eigen SimplicialLDLT > 500 (not finished)
//   The supernodal factorisation runs BLAS-3 on the fronts; L has 6x the nonzeros of R
//   (350k vs 56k) and costs 126 Mflop with AMD, 117 with METIS, 120 with NESDIS: the nested-
//   dissection orderings save < 7 % of the flops and lose it in ordering time at this N.
//   At larger N they win (session 4, pcg_reuse, gammadot 0.74, steady shear after 0.3 strain,
//   0.05 timed, load ~3; ms/step AMD vs METIS, L nonzeros, factor Mflop):
//     N =  250:   5.6 vs   6.1   L 0.30M vs 0.31M    99 vs   96 Mflop
//     N =  500:  19.3 vs  14.3   L 0.98M vs 0.92M   592 vs  456
//     N = 1000:  57.7 vs  55.1   L 3.10M vs 2.60M  3427 vs 2057
//     N = 2000: 243   vs 166     L 9.79M vs 7.23M 19317 vs 8956
//   so the default ordering "auto" takes AMD below 500 particles and METIS from 500 on
//   (kMetisFromParticles). Cost per step then grows as N^1.6 (L's fill as N^1.5): a direct
//   factor of a 3-D contact network cannot be linear in N (nested dissection's fill is at best
//   N^(4/3)); bench_sim_study iterative measures the O(N)-per-iteration alternatives.
//   On the real matrix (N = 250 / 500 / 1000 / 2000, from zero, to 1e-6): Eigen's CG with
//   IncompleteCholesky needs 59 / 67 / 67 / 75 iterations but its setup costs 26-190 ms;
//   diagonal (Jacobi) CG 161 / 173 / 180 / 196 iterations, 12 / 25 / 55 / 110 ms. The
//   iteration count barely grows with N, so a block-Jacobi CG warm-started from the previous
//   solve (CorrectorSolve::kCgJacobi, 41-44 iterations per solve) is linear in N per step:
//   bench_sim_study scaling corrector=cg_jacobi (same conditions as the table above):
//   11.0 / 20.3 / 46.0 / 119.8 ms/step against pcg_reuse's 5.6-6.1 / 14.3 / 55.1 / 166
//   (METIS); per CG iteration and particle 0.48 / 0.47 / 0.51 / 0.63 us (the growth is the
//   matrix leaving the cache). pcg_reuse stays the default: faster below ~1000 particles,
//   where production runs are (N = 500), and exact to restart. With `threads = 2` (OpenMP) the
//   CG loops of cg_jacobi run 1.11x faster in wall time at N = 1000 (42.7 -> 38.6 ms/step) and
//   1.38x at N = 2000 (119.6 -> 86.9): the product is memory-bound and each CG iteration has
//   five fork/joins; the assembly stays serial.
//   Eigen's simplicial factorisations are column by column and 3-10x slower.
//   Skin: 0.4 -> 0.2 -> 0.03 cuts the factor flops 126 -> 91 -> 87 Mflop but rebuilds (and
//   re-analyses) more often; measured in steady state at N = 500 (below), 0.25 is 25 % faster
//   per unit strain than 0.4 with pcg_reuse (the triangular solves shrink with L), so 0.25 is
//   the default since session 3.
//
//   Step strategies, N = 250, gammadot = 0.1, ms per step: factorize 43, pcg (corrector by PCG
//   with the predictor's factor, 3.2-3.5 iterations) 28, pcg_reuse (factor kept across steps,
//   refactorised when PCG needs > 8 iterations or a stress sample is due: 0.06 factorisations
//   per step, 6.2 iterations per solve) 5.6.
//   N = 500: factorize 116 ms/step = 532 CPU-s per unit strain (gammadot = 0.1); pcg_reuse
//   23.6 ms/step = 109 CPU-s/strain at 0.1, 20.1 ms = 73 CPU-s/strain at 0.74, 19.4 ms =
//   76 CPU-s/strain at 5 (LF_DEM reference: ~400 CPU-s/strain at 0.1). With pcg_reuse the
//   triangular solves of the PCG iterations are 70 % of a step, the factorisation 17-25 %.
//   The symbolic analysis costs < 0.15 ms per step amortised (one per neighbour-list rebuild).
//   Re-measured in steady state at load ~3 (pcg_reuse, N = 500, 5 strain untimed, then 0.5
//   timed): gammadot 0.1: 3506 steps/strain (LF_DEM: ~3500), 21.9 ms/step, 76.7 CPU-s/strain
//   (LF_DEM/5.2); gammadot 5: 3646 steps, 18.7 ms, 68.3 CPU-s/strain. Skin 0.25 instead of 0.4:
//   56.2 and 57.4 CPU-s/strain (fewer structural zeros in L; more rebuilds, 28 vs 17 per 0.5
//   strain). The 109 above was measured under load ~11 (shared caches), so ~+-30 % it is.
namespace {
double cpu_seconds() { return thread_cpu_seconds(); }
bool is_cholmod(LinearSolver s) {
  return s == LinearSolver::kCholmodSupernodal || s == LinearSolver::kCholmodSimplicial;
}
/// The factorisations here are small (fronts of a few hundred rows): OpenBLAS's threads cost
/// more in synchronisation (measured: 2-3x the user time in sys time on this 2-core machine)
/// than they gain, and make the run depend on the machine's load. When the process' BLAS is
/// OpenBLAS, pin it to one thread (found at run time, so any BLAS still links).
void pin_openblas_to_one_thread() {
  using SetThreads = void (*)(int);
  static const bool done = [] {
    if (void* f = dlsym(RTLD_DEFAULT, "openblas_set_num_threads")) {
      reinterpret_cast<SetThreads>(f)(1);
    }
    return true;
  }();
  (void)done;
}
}  // namespace

struct ResistanceSystem::Backend {
  Backend(LinearSolver s, FillOrdering ordering) : solver(s) {
    if (is_cholmod(solver)) {
      pin_openblas_to_one_thread();
      cholmod_start(&common);
      common.print = 0;  // the library never prints
      common.error_handler = nullptr;
      common.supernodal =
          solver == LinearSolver::kCholmodSupernodal ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
      // Simplicial CHOLMOD: keep LL^T (not LDL^T), so a non-SPD matrix fails the same way.
      common.final_ll = 1;
      common.nmethods = 1;
      switch (ordering) {
        case FillOrdering::kAmd:
          common.method[0].ordering = CHOLMOD_AMD;
          break;
        case FillOrdering::kMetis:
          common.method[0].ordering = CHOLMOD_METIS;
          break;
        case FillOrdering::kNesdis:
          common.method[0].ordering = CHOLMOD_NESDIS;
          break;
        case FillOrdering::kAuto:  // resolved by the caller (effective_ordering); AMD if not
          common.method[0].ordering = CHOLMOD_AMD;
          break;
      }
      common.postorder = 1;
      started = true;
    }
  }
  ~Backend() {
    if (started) {
      release_factor();
      if (x != nullptr) cholmod_free_dense(&x, &common);
      if (y != nullptr) cholmod_free_dense(&y, &common);
      if (e != nullptr) cholmod_free_dense(&e, &common);
      if (b != nullptr) cholmod_free_dense(&b, &common);
      cholmod_finish(&common);
    }
  }
  Backend(const Backend&) = delete;
  Backend& operator=(const Backend&) = delete;

  void release_factor() {
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
  }

  LinearSolver solver;
  cholmod_common common{};
  bool started = false;
  cholmod_factor* factor = nullptr;
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  cholmod_dense* b = nullptr;

  using SpMat = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  Eigen::SimplicialLLT<SpMat, Eigen::Upper> llt;
  Eigen::SimplicialLDLT<SpMat, Eigen::Upper> ldlt;
  Eigen::VectorXd tmp;
};

ResistanceSystem::ResistanceSystem(LinearSolver solver, FillOrdering ordering)
    : solver_(solver), ordering_(ordering), backend_(std::make_unique<Backend>(solver, ordering)) {}
ResistanceSystem::~ResistanceSystem() = default;
ResistanceSystem::ResistanceSystem(ResistanceSystem&&) noexcept = default;
ResistanceSystem& ResistanceSystem::operator=(ResistanceSystem&&) noexcept = default;

void ResistanceSystem::set_pattern(int n_particles, std::span<const std::int32_t> first,
                                   std::span<const std::int32_t> second) {
  SHEARREV_CHECK(first.size() == second.size(), "pair arrays differ in length");
  n_ = n_particles;
  pair_first_.assign(first.begin(), first.end());
  pair_second_.assign(second.begin(), second.end());
  lower_count_.assign(static_cast<std::size_t>(n_), 0);
  pair_slot_.resize(first.size());
  // Pairs are sorted by first, so scanning them in order visits the lower neighbours of each
  // column particle j in ascending row order, as CSC needs.
  for (std::size_t p = 0; p < first.size(); ++p) {
    SHEARREV_CHECK(first[p] < second[p], "pair not ordered");
    pair_slot_[p] = lower_count_[second[p]]++;
  }
  std::vector<std::vector<int>> lower(static_cast<std::size_t>(n_));
  for (int j = 0; j < n_; ++j) lower[j].reserve(static_cast<std::size_t>(lower_count_[j]));
  for (std::size_t p = 0; p < first.size(); ++p) lower[second[p]].push_back(first[p]);
  const int dim = 6 * n_;
  col_ptr_.assign(static_cast<std::size_t>(dim) + 1, 0);
  for (int j = 0; j < n_; ++j) {
    for (int c = 0; c < 6; ++c) col_ptr_[6 * j + c + 1] = 6 * lower_count_[j] + c + 1;
  }
  for (int c = 0; c < dim; ++c) col_ptr_[c + 1] += col_ptr_[c];
  row_index_.resize(static_cast<std::size_t>(col_ptr_[dim]));
  for (int j = 0; j < n_; ++j) {
    for (int c = 0; c < 6; ++c) {
      int pos = col_ptr_[6 * j + c];
      for (int i : lower[j]) {
        for (int r = 0; r < 6; ++r) row_index_[pos++] = 6 * i + r;
      }
      for (int r = 0; r <= c; ++r) row_index_[pos++] = 6 * j + r;
    }
  }
  values_.assign(row_index_.size(), 0.0);
  analysed_ = false;
  factor_valid_ = false;
}

void ResistanceSystem::clear_values() { std::fill(values_.begin(), values_.end(), 0.0); }

void ResistanceSystem::add_diagonal(int particle, const Block6& block) {
  for (int c = 0; c < 6; ++c) {
    const std::size_t base = diag_offset(particle, 0, c);
    for (int r = 0; r <= c; ++r) values_[base + r] += block[r * 6 + c];
  }
}

void ResistanceSystem::add_pair(std::size_t pair_index, const PairResistance& block) {
  const int i = pair_first_[pair_index];
  const int j = pair_second_[pair_index];
  add_diagonal(i, block.r11);
  add_diagonal(j, block.r22);
  const int k = pair_slot_[pair_index];
  for (int c = 0; c < 6; ++c) {
    double* col = values_.data() + col_ptr_[6 * j + c] + 6 * k;
    for (int r = 0; r < 6; ++r) col[r] += block.r12[r * 6 + c];
  }
}

Status ResistanceSystem::factorize() {
  factor_valid_ = false;
  const int dim = dimension();
  if (is_cholmod(solver_)) {
    cholmod_sparse a{};
    a.nrow = static_cast<std::size_t>(dim);
    a.ncol = static_cast<std::size_t>(dim);
    a.nzmax = values_.size();
    a.p = col_ptr_.data();
    a.i = row_index_.data();
    a.x = values_.data();
    a.stype = 1;
    a.itype = CHOLMOD_INT;
    a.xtype = CHOLMOD_REAL;
    a.dtype = CHOLMOD_DOUBLE;
    a.sorted = 1;
    a.packed = 1;
    auto& be = *backend_;
    if (!analysed_) {
      const double t0 = cpu_seconds();
      be.release_factor();
      be.factor = cholmod_analyze(&a, &be.common);
      analysis_seconds_ += cpu_seconds() - t0;
      factor_nnz_ = be.common.lnz;
      factor_flops_ = be.common.fl;
      if (be.factor == nullptr) {
        return make_error(ErrorCode::kNumerical,
                          "resistance matrix: CHOLMOD symbolic analysis failed (status {})",
                          be.common.status);
      }
      analysed_ = true;
      ++analyses_;
    }
    const int ok = cholmod_factorize(&a, be.factor, &be.common);
    if (ok == 0 || be.common.status == CHOLMOD_NOT_POSDEF || be.factor->minor < be.factor->n) {
      return make_error(ErrorCode::kNumerical,
                        "resistance matrix is not positive definite (CHOLMOD stopped at column "
                        "{} of {}, particle {}): a pair resistance went negative or non-finite",
                        be.factor->minor, dim, be.factor->minor / 6);
    }
    factor_valid_ = true;
    return Status::ok();
  }
  Eigen::Map<const Backend::SpMat> a(dim, dim, static_cast<int>(values_.size()), col_ptr_.data(),
                                     row_index_.data(), values_.data());
  auto& be = *backend_;
  Eigen::ComputationInfo info = Eigen::Success;
  if (solver_ == LinearSolver::kEigenSimplicialLlt) {
    if (!analysed_) {
      const double t0 = cpu_seconds();
      be.llt.analyzePattern(a);
      analysis_seconds_ += cpu_seconds() - t0;
      analysed_ = true;
      ++analyses_;
    }
    be.llt.factorize(a);
    info = be.llt.info();
  } else {
    if (!analysed_) {
      const double t0 = cpu_seconds();
      be.ldlt.analyzePattern(a);
      analysis_seconds_ += cpu_seconds() - t0;
      analysed_ = true;
      ++analyses_;
    }
    be.ldlt.factorize(a);
    info = be.ldlt.info();
    if (info == Eigen::Success && (be.ldlt.vectorD().array() <= 0.0).any()) {
      info = Eigen::NumericalIssue;
    }
  }
  if (info != Eigen::Success) {
    return make_error(ErrorCode::kNumerical,
                      "resistance matrix is not positive definite (Eigen factorisation of {} "
                      "unknowns failed)",
                      dim);
  }
  factor_valid_ = true;
  return Status::ok();
}

Status ResistanceSystem::solve(std::span<double> rhs) {
  const int dim = dimension();
  SHEARREV_CHECK(static_cast<int>(rhs.size()) == dim, "rhs size");
  auto& be = *backend_;
  if (is_cholmod(solver_)) {
    if (be.b == nullptr || static_cast<int>(be.b->nrow) != dim) {
      if (be.b != nullptr) cholmod_free_dense(&be.b, &be.common);
      be.b = cholmod_allocate_dense(static_cast<std::size_t>(dim), 1, static_cast<std::size_t>(dim),
                                    CHOLMOD_REAL, &be.common);
    }
    std::copy(rhs.begin(), rhs.end(), static_cast<double*>(be.b->x));
    const int ok = cholmod_solve2(CHOLMOD_A, be.factor, be.b, nullptr, &be.x, nullptr, &be.y, &be.e,
                                  &be.common);
    if (ok == 0) {
      return make_error(ErrorCode::kNumerical, "CHOLMOD solve failed (status {})",
                        be.common.status);
    }
    const double* xs = static_cast<const double*>(be.x->x);
    std::copy(xs, xs + dim, rhs.begin());
    return Status::ok();
  }
  Eigen::Map<Eigen::VectorXd> v(rhs.data(), dim);
  if (solver_ == LinearSolver::kEigenSimplicialLlt) {
    be.tmp = be.llt.solve(v);
  } else {
    be.tmp = be.ldlt.solve(v);
  }
  v = be.tmp;
  return Status::ok();
}

// Hand-written PCG rather than Eigen::ConjugateGradient: the preconditioner is the Cholesky
// factor of a DIFFERENT (the predictor's) matrix held by whichever back end is active, and the
// operator is our own upper-triangle CSC product; the textbook iteration is shorter than the
// adapter classes Eigen would need.
template <class Preconditioner>
Expected<ResistanceSystem::PcgReport> ResistanceSystem::conjugate_gradients(
    std::span<const double> b, std::span<double> x, double tolerance, int max_iterations,
    Preconditioner&& precondition) {
  const std::size_t dim = static_cast<std::size_t>(dimension());
  SHEARREV_CHECK(b.size() == dim && x.size() == dim, "pcg vector sizes");
  cg_r_.resize(dim);
  cg_z_.resize(dim);
  cg_p_.resize(dim);
  cg_q_.resize(dim);
  [[maybe_unused]] const int threads = threads_;  // read by the OpenMP pragmas only
  auto dotp = [=](const std::vector<double>& u, const std::vector<double>& v) {
    double s = 0.0;
#ifdef SHEARREV_HAVE_OPENMP
#pragma omp parallel for schedule(static) reduction(+ : s) num_threads(threads) if (threads > 1)
#endif
    for (std::size_t k = 0; k < dim; ++k) s += u[k] * v[k];
    return s;
  };
  double bb = 0.0;
  for (double v : b) bb += v * v;
  PcgReport rep;
  if (bb == 0.0) {
    std::fill(x.begin(), x.end(), 0.0);
    rep.converged = true;
    return rep;
  }
  const double bnorm = std::sqrt(bb);
  if (std::all_of(x.begin(), x.end(), [](double v) { return v == 0.0; })) {
    std::copy(b.begin(), b.end(), cg_r_.begin());  // r = b - R 0: skip the product
  } else {
    multiply(x, cg_q_);
    for (std::size_t k = 0; k < dim; ++k) cg_r_[k] = b[k] - cg_q_[k];
  }
  rep.relative_residual = std::sqrt(dotp(cg_r_, cg_r_)) / bnorm;
  if (rep.relative_residual <= tolerance) {
    rep.converged = true;
    return rep;
  }
  cg_z_ = cg_r_;
  SHEARREV_RETURN_IF_ERROR(precondition(cg_z_));
  cg_p_ = cg_z_;
  double rz = dotp(cg_r_, cg_z_);
  for (int it = 1; it <= max_iterations; ++it) {
    multiply(cg_p_, cg_q_);
    const double pq = dotp(cg_p_, cg_q_);
    if (!(pq > 0.0) || !std::isfinite(pq)) break;  // not SPD or breakdown: refactorise
    const double alpha = rz / pq;
#ifdef SHEARREV_HAVE_OPENMP
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
    for (std::size_t k = 0; k < dim; ++k) {
      x[k] += alpha * cg_p_[k];
      cg_r_[k] -= alpha * cg_q_[k];
    }
    rep.iterations = it;
    rep.relative_residual = std::sqrt(dotp(cg_r_, cg_r_)) / bnorm;
    if (rep.relative_residual <= tolerance) {
      rep.converged = true;
      return rep;
    }
    cg_z_ = cg_r_;
    SHEARREV_RETURN_IF_ERROR(precondition(cg_z_));
    const double rz_new = dotp(cg_r_, cg_z_);
    const double beta = rz_new / rz;
    rz = rz_new;
#ifdef SHEARREV_HAVE_OPENMP
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
    for (std::size_t k = 0; k < dim; ++k) cg_p_[k] = cg_z_[k] + beta * cg_p_[k];
  }
  return rep;
}

Expected<ResistanceSystem::PcgReport> ResistanceSystem::solve_pcg(std::span<const double> b,
                                                                  std::span<double> x,
                                                                  double tolerance,
                                                                  int max_iterations) {
  SHEARREV_CHECK(factor_valid_, "solve_pcg needs a factor of the current pattern");
  return conjugate_gradients(b, x, tolerance, max_iterations,
                             [this](std::vector<double>& z) { return solve(z); });
}

Expected<ResistanceSystem::PcgReport> ResistanceSystem::solve_cg_block_jacobi(
    std::span<const double> b, std::span<double> x, double tolerance, int max_iterations) {
  // Block-Jacobi preconditioner: the inverse of each particle's 6x6 diagonal block (drag plus
  // the sum of its pair self-blocks), by Eigen's LLT. Cheap (N small factorisations) and O(N)
  // to apply; it captures each particle's own stiffness, not the stiff couplings of touching
  // pairs, which is why CG needs ~100-200 iterations (measured, bench_sim_study iterative).
  block_inverse_.resize(36 * static_cast<std::size_t>(n_));
  for (int p = 0; p < n_; ++p) {
    Eigen::Matrix<double, 6, 6> m;
    for (int c = 0; c < 6; ++c) {
      for (int r = 0; r <= c; ++r) m(r, c) = m(c, r) = values_[diag_offset(p, r, c)];
    }
    Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(m);
    if (llt.info() != Eigen::Success) {
      return make_error(ErrorCode::kNumerical,
                        "resistance matrix: the diagonal block of particle {} is not positive "
                        "definite",
                        p);
    }
    const Eigen::Matrix<double, 6, 6> inv = llt.solve(Eigen::Matrix<double, 6, 6>::Identity());
    std::copy(inv.data(), inv.data() + 36, block_inverse_.begin() + 36 * p);
  }
  return conjugate_gradients(b, x, tolerance, max_iterations, [this](std::vector<double>& z) {
#ifdef SHEARREV_HAVE_OPENMP
#pragma omp parallel for schedule(static) num_threads(threads_) if (threads_ > 1)
#endif
    for (int p = 0; p < n_; ++p) {
      double r[6];
      double* zp = z.data() + 6 * static_cast<std::size_t>(p);
      std::copy(zp, zp + 6, r);
      const double* inv = block_inverse_.data() + 36 * static_cast<std::size_t>(p);
      for (int i = 0; i < 6; ++i) {
        double v = 0.0;
        for (int k = 0; k < 6; ++k) v += inv[k * 6 + i] * r[k];  // column-major, symmetric
        zp[i] = v;
      }
    }
    return Status::ok();
  });
}

void ResistanceSystem::multiply(std::span<const double> x, std::span<double> y) const {
  const int dim = dimension();
  // Upper-triangle storage: column c adds R_rc x_c to y_r (a scatter) and R_rc x_r to y_c.
  auto columns = [&](int c0, int c1, double* out) {
    for (int c = c0; c < c1; ++c) {
      for (int k = col_ptr_[c]; k < col_ptr_[c + 1]; ++k) {
        const int r = row_index_[k];
        out[r] += values_[k] * x[c];
        if (r != c) out[c] += values_[k] * x[r];
      }
    }
  };
#ifdef SHEARREV_HAVE_OPENMP
  if (threads_ > 1) {
    // Each thread takes a contiguous block of columns and scatters into its own buffer (rows
    // below its block are written by other columns too); the buffers are summed row-wise.
    const int t = threads_;
    const std::size_t d = static_cast<std::size_t>(dim);
    thread_y_.assign(d * static_cast<std::size_t>(t), 0.0);
#pragma omp parallel num_threads(t)
    {
      const int id = omp_get_thread_num();
      const int nt = omp_get_num_threads();
      const int c0 = static_cast<int>(static_cast<long long>(dim) * id / nt);
      const int c1 = static_cast<int>(static_cast<long long>(dim) * (id + 1) / nt);
      columns(c0, c1, thread_y_.data() + d * static_cast<std::size_t>(id));
#pragma omp barrier
#pragma omp for schedule(static)
      for (int r = 0; r < dim; ++r) {
        double s = 0.0;
        for (int k = 0; k < nt; ++k) s += thread_y_[d * static_cast<std::size_t>(k) + r];
        y[r] = s;
      }
    }
    return;
  }
#endif
  std::fill(y.begin(), y.end(), 0.0);
  columns(0, dim, y.data());
}

std::vector<double> ResistanceSystem::to_dense() const {
  const int dim = dimension();
  std::vector<double> dense(static_cast<std::size_t>(dim) * dim, 0.0);
  for (int c = 0; c < dim; ++c) {
    for (int k = col_ptr_[c]; k < col_ptr_[c + 1]; ++k) {
      const int r = row_index_[k];
      dense[static_cast<std::size_t>(r) * dim + c] = values_[k];
      dense[static_cast<std::size_t>(c) * dim + r] = values_[k];
    }
  }
  return dense;
}

}  // namespace shearrev::sim
