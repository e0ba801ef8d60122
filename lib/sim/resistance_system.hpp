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
/// Why CHOLMOD supernodal is the default (bench_sim, this machine, OpenBLAS, one thread,
/// N = 500, phi = 0.51, sheared CLM configuration; see resistance_system.cpp for the figures):
/// the supernodal factorisation runs dense BLAS-3 kernels on the 6x6-block fronts, which the
/// simplicial (column-by-column) Eigen factorisations cannot.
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
  explicit ResistanceSystem(LinearSolver solver);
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

  /// y = R x (for tests and diagnostics), x and y of 6N entries.
  void multiply(std::span<const double> x, std::span<double> y) const;
  /// Dense copy of the full symmetric matrix (tests only; 6N x 6N, row-major).
  [[nodiscard]] std::vector<double> to_dense() const;

  [[nodiscard]] int dimension() const { return 6 * n_; }
  [[nodiscard]] std::size_t nonzeros() const { return values_.size(); }
  [[nodiscard]] int analyses() const { return analyses_; }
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
  int analyses_ = 0;

  struct Backend;
  std::unique_ptr<Backend> backend_;
};

}  // namespace shearrev::sim
