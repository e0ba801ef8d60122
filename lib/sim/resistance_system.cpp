#include "sim/resistance_system.hpp"

#include <cholmod.h>
#include <dlfcn.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>

#include "core/check.hpp"

namespace shearrev::sim {

// Measured on this machine (bench_sim BM_FactorizeAndSolve, N = 500, phi = 0.51, sheared CLM
// state, 6N = 3000 unknowns; see the report in bench/sim_benchmark.cpp): CHOLMOD supernodal
// factorise+solve is the fastest of the three back ends; its symbolic analysis (AMD) costs about
// as much as one factorisation and is done once per neighbour-list rebuild, not per step.
namespace {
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
  explicit Backend(LinearSolver s) : solver(s) {
    if (solver == LinearSolver::kCholmodSupernodal) {
      pin_openblas_to_one_thread();
      cholmod_start(&common);
      common.print = 0;  // the library never prints
      common.error_handler = nullptr;
      common.supernodal = CHOLMOD_SUPERNODAL;
      common.nmethods = 1;
      common.method[0].ordering = CHOLMOD_AMD;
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

ResistanceSystem::ResistanceSystem(LinearSolver solver)
    : solver_(solver), backend_(std::make_unique<Backend>(solver)) {}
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
  const int dim = dimension();
  if (solver_ == LinearSolver::kCholmodSupernodal) {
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
      be.release_factor();
      be.factor = cholmod_analyze(&a, &be.common);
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
    return Status::ok();
  }
  Eigen::Map<const Backend::SpMat> a(dim, dim, static_cast<int>(values_.size()), col_ptr_.data(),
                                     row_index_.data(), values_.data());
  auto& be = *backend_;
  Eigen::ComputationInfo info = Eigen::Success;
  if (solver_ == LinearSolver::kEigenSimplicialLlt) {
    if (!analysed_) {
      be.llt.analyzePattern(a);
      analysed_ = true;
      ++analyses_;
    }
    be.llt.factorize(a);
    info = be.llt.info();
  } else {
    if (!analysed_) {
      be.ldlt.analyzePattern(a);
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
  return Status::ok();
}

Status ResistanceSystem::solve(std::span<double> rhs) {
  const int dim = dimension();
  SHEARREV_CHECK(static_cast<int>(rhs.size()) == dim, "rhs size");
  auto& be = *backend_;
  if (solver_ == LinearSolver::kCholmodSupernodal) {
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

void ResistanceSystem::multiply(std::span<const double> x, std::span<double> y) const {
  std::fill(y.begin(), y.end(), 0.0);
  const int dim = dimension();
  for (int c = 0; c < dim; ++c) {
    for (int k = col_ptr_[c]; k < col_ptr_[c + 1]; ++k) {
      const int r = row_index_[k];
      y[r] += values_[k] * x[c];
      if (r != c) y[c] += values_[k] * x[r];
    }
  }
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
