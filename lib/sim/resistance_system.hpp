#pragma once
/// The sparse 6N x 6N resistance matrix (one-body drag + pair blocks) and its Cholesky solve.
///
/// Storage: compressed sparse columns of the UPPER triangle, 6x6 dense blocks per listed pair
/// (the Verlet pairs, so the pattern changes only when the neighbour list is rebuilt and the
/// symbolic analysis is reused between rebuilds). Pairs outside the lubrication range keep
/// explicit zeros in their block; the one-body drag keeps the matrix positive definite.
///
/// Back ends (LinearSolver): CHOLMOD supernodal LL^T (AMD ordering, cholmod_analyze once per
/// pattern, cholmod_factorize per solve) or Eigen's SimplicialLLT / SimplicialLDLT
/// (analyzePattern once per pattern, factorize per solve).
///
/// Why CHOLMOD supernodal is the default (figures in resistance_system.cpp): the supernodal
/// factorisation runs dense BLAS-3 kernels on the 6x6-block fronts, 2.7x faster than CHOLMOD
/// simplicial and > 10x faster than Eigen's simplicial factorisations at N = 250. Ordering
/// (FillOrdering::kAuto): AMD below 500 particles, where METIS/NESDIS save < 7 % of the flops
/// and cost more to compute; METIS from 500, where it cuts the flops by 40-54 % at N = 1000-2000.
/// solve_pcg lets the Heun steps reuse one factor over many solves (CorrectorSolve).
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/status.hpp"
#include "sim/pair_forces.hpp"
#include "sim/params.hpp"

namespace shearrev::sim {

class ResistanceSystem {
 public:
  explicit ResistanceSystem(LinearSolver solver, FillOrdering ordering = FillOrdering::kAmd);
  ~ResistanceSystem();
  ResistanceSystem(const ResistanceSystem&) = delete;
  ResistanceSystem& operator=(const ResistanceSystem&) = delete;
  ResistanceSystem(ResistanceSystem&&) noexcept;
  ResistanceSystem& operator=(ResistanceSystem&&) noexcept;

  /// Sets the block pattern: n particles and the listed pairs (first < second, sorted).
  /// Invalidates the symbolic factorisation.
  void set_pattern(int n_particles, std::span<const std::int32_t> first,
                   std::span<const std::int32_t> second);

  /// Zeroes all values (keeps the pattern).
  void clear_values();
  /// Adds a diagonal 6x6 block value (upper part is used; the block is symmetric).
  void add_diagonal(int particle, const Block6& block);
  /// Adds a diagonal entry (0..5) of a particle block.
  void add_diagonal_entry(int particle, int k, double value) {
    values_[diag_offset(particle, k, k)] += value;
  }
  /// Adds the full pair resistance of listed pair `pair_index`.
  void add_pair(std::size_t pair_index, const PairResistance& block);

  /// Numeric factorisation (symbolic analysis first if the pattern changed). Error
  /// (kNumerical) when the matrix is not positive definite.
  Status factorize();
  /// Solves R x = b in place (b has 6N entries) with the current factor.
  Status solve(std::span<double> rhs_to_solution);

  /// Outcome of solve_pcg.
  struct PcgReport {
    int iterations = 0;              ///< CG iterations (each one solve + one product)
    double relative_residual = 0.0;  ///< |b - R x| / |b| at exit
    bool converged = false;          ///< relative_residual <= tolerance
  };
  /// Solves R x = b for the CURRENT values by conjugate gradients preconditioned with the
  /// factor of the last factorize() (the values may have changed since, the pattern not).
  /// x holds the initial guess on entry (zero is fine) and the iterate on exit. Not converging
  /// is not an error: the caller refactorises.
  Expected<PcgReport> solve_pcg(std::span<const double> b, std::span<double> x, double tolerance,
                                int max_iterations);
  /// Solves R x = b for the current values by conjugate gradients preconditioned with the
  /// inverses of the 6x6 diagonal blocks (no factor needed; O(N) per iteration). x holds the
  /// initial guess on entry. Error (kNumerical) when a diagonal block is not positive definite.
  Expected<PcgReport> solve_cg_block_jacobi(std::span<const double> b, std::span<double> x,
                                            double tolerance, int max_iterations);
  /// Threads for solve_cg_block_jacobi's loops and multiply() (>= 1; OpenMP builds only).
  void set_threads(int threads) { threads_ = threads < 1 ? 1 : threads; }
  /// True after a successful factorize() with the current pattern.
  [[nodiscard]] bool has_factor() const { return factor_valid_; }

  /// y = R x (for tests and diagnostics), x and y of 6N entries.
  void multiply(std::span<const double> x, std::span<double> y) const;
  /// Read-only view of the stored upper triangle in compressed sparse columns (diagnostics and
  /// benchmarks of other solvers; valid until the pattern or values change).
  struct UpperCsc {
    std::span<const int> col_ptr;    ///< 6N + 1 column starts
    std::span<const int> row_index;  ///< row of each stored entry (rows <= column)
    std::span<const double> values;
  };
  [[nodiscard]] UpperCsc upper_csc() const { return {col_ptr_, row_index_, values_}; }
  /// Dense copy of the full symmetric matrix (tests only; 6N x 6N, row-major).
  [[nodiscard]] std::vector<double> to_dense() const;

  [[nodiscard]] int dimension() const { return 6 * n_; }
  [[nodiscard]] std::size_t nonzeros() const { return values_.size(); }
  [[nodiscard]] int analyses() const { return analyses_; }
  /// Nonzeros of the Cholesky factor L and flops of one numeric factorisation, as predicted by
  /// the last symbolic analysis (CHOLMOD back ends; 0 for Eigen).
  [[nodiscard]] double factor_nonzeros() const { return factor_nnz_; }
  [[nodiscard]] double factor_flops() const { return factor_flops_; }
  /// Process CPU seconds spent in symbolic analyses (ordering + symbolic factorisation).
  [[nodiscard]] double analysis_seconds() const { return analysis_seconds_; }
  [[nodiscard]] LinearSolver solver() const { return solver_; }

 private:
  [[nodiscard]] std::size_t diag_offset(int particle, int row, int col) const {
    // Column 6p+col holds (off-diagonal blocks, then the diagonal rows 6p..6p+col).
    const int c = 6 * particle + col;
    return static_cast<std::size_t>(col_ptr_[c]) +
           6 * static_cast<std::size_t>(lower_count_[particle]) + static_cast<std::size_t>(row);
  }

  LinearSolver solver_;
  int n_ = 0;
  std::vector<int> col_ptr_;
  std::vector<int> row_index_;
  std::vector<double> values_;
  std::vector<int> lower_count_;  ///< per particle j: listed pairs (i, j) with i < j
  std::vector<int> pair_slot_;    ///< per pair: index k of i among the lower neighbours of j
  std::vector<std::int32_t> pair_first_;
  std::vector<std::int32_t> pair_second_;
  bool analysed_ = false;
  bool factor_valid_ = false;
  int analyses_ = 0;
  double factor_nnz_ = 0.0;
  double factor_flops_ = 0.0;
  double analysis_seconds_ = 0.0;
  FillOrdering ordering_ = FillOrdering::kAmd;
  std::vector<double> cg_r_, cg_z_, cg_p_, cg_q_;  ///< PCG work vectors (6N each)
  std::vector<double> block_inverse_;              ///< kCgJacobi: 36 per particle
  int threads_ = 1;
  mutable std::vector<double> thread_y_;  ///< multiply(): per-thread partial products

  template <class Preconditioner>
  Expected<PcgReport> conjugate_gradients(std::span<const double> b, std::span<double> x,
                                          double tolerance, int max_iterations,
                                          Preconditioner&& precondition);

  struct Backend;
  std::unique_ptr<Backend> backend_;
};

}  // namespace shearrev::sim
