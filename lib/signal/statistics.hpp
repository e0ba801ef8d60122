#pragma once
/// Small, allocation-free statistics on spans: means, straight-line fits and block-averaged
/// standard errors for correlated samples.
#include <concepts>
#include <cstddef>
#include <span>

#include "core/time_axis.hpp"

namespace shearrev::signal {

/// Arithmetic mean; NaN for an empty span.
[[nodiscard]] double mean(std::span<const double> x);

/// Ordinary least-squares straight line y = intercept + slope * x.
struct LinearFit {
  double slope = 0.0;
  double intercept = 0.0;
  double slope_stderr = 0.0;  ///< from the residual variance (n - 2 degrees of freedom)
  double intercept_stderr = 0.0;
  double residual_rms = 0.0;  ///< sqrt(sum r^2 / (n - 2)), same unit as y
  double x_mean = 0.0;        ///< the mean of x the fit is centred on (set when n >= 2)
  double y_mean = 0.0;        ///< and the mean of y: mean(x), mean(y) bit for bit
  std::size_t n = 0;
  bool valid = false;  ///< false when n < 2 or all x are equal
};
/// Fits a line to (x, y). Numerically centred on the mean of x, so large time offsets are fine.
[[nodiscard]] LinearFit fit_line(std::span<const double> x, std::span<const double> y);

/// mean and fit_line with times as x: the same bits as on the times' samples, for a stored or
/// a uniform (computed) axis. Templates only so that a vector argument, which converts to both
/// a span and a TimeAxis, still picks the span overloads above.
[[nodiscard]] double mean_of_times(const TimeAxis& t);
[[nodiscard]] LinearFit fit_line_of_times(const TimeAxis& t, std::span<const double> y);
template <std::same_as<TimeAxis> T>
[[nodiscard]] double mean(const T& t) {
  return mean_of_times(t);
}
template <std::same_as<TimeAxis> T>
[[nodiscard]] LinearFit fit_line(const T& t, std::span<const double> y) {
  return fit_line_of_times(t, y);
}

/// Mean and standard error of a correlated series by block averaging: the one result type of the
/// four block averages below (pair-merging levels, plain and weighted; a fixed number of
/// contiguous blocks, plain and weighted, as the simulator summarises a steady state).
struct BlockAverage {
  double mean = 0.0;            ///< (weighted) mean, same unit as x
  double standard_error = 0.0;  ///< standard error of the mean, same unit as x
  double naive_stderr = 0.0;    ///< the same with every sample its own block (independent samples)
  std::size_t n = 0;            ///< samples used
  std::size_t block_size = 1;  ///< samples per block at the chosen level (fixed blocks: n / blocks)
};

/// Pair-merging block averaging (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)): the series
/// is repeatedly halved into pair averages; the standard error estimate rises with block size
/// until blocks are longer than the correlation time, then plateaus. We return the largest
/// estimate among block levels that still have at least `min_blocks` blocks, which is
/// conservative (it never under-reports the plateau). NaN for no samples, infinite error for one.
[[nodiscard]] BlockAverage block_average(std::span<const double> x, std::size_t min_blocks = 16);

/// Block averaging of a weighted series (the strain-weighted window means of the reversal
/// read-off): the same pair-merging levels as block_average, where a block's weight is the sum of
/// its samples' weights w_i >= 0 and its value the weighted mean. At a level with B blocks of
/// weights W_b and means m_b around the weighted mean m, the standard error of m is
///     SE^2 = B / (B - 1) * sum_b W_b^2 (m_b - m)^2 / (sum_b W_b)^2,
/// which is the usual sd/sqrt(B) for equal weights. Returns the largest estimate among levels with
/// at least `min_blocks` blocks (as block_average); NaN mean for no samples or zero total weight,
/// infinite error for one sample.
[[nodiscard]] BlockAverage weighted_block_average(std::span<const double> x,
                                                  std::span<const double> w,
                                                  std::size_t min_blocks = 16);

/// Block averaging over a fixed number of contiguous blocks (the simulator's steady-state errors,
/// `ProtocolParams::blocks`): the mean of all samples, and the standard error of the mean of the
/// min(blocks, n) block means, sd(block means) / sqrt(blocks); block b holds the samples
/// [b n / blocks, (b + 1) n / blocks). Mean 0 and error 0 for no samples; error 0 for fewer than
/// two blocks.
[[nodiscard]] BlockAverage fixed_block_average(std::span<const double> x, std::size_t blocks);

/// The same with weights w_i > 0 (e.g. the strain each sample spans): the weighted mean, and the
/// standard error of min(blocks, n) contiguous blocks of (nearly) equal total weight (a sample goes
/// to the block that holds the midpoint of its weight interval; empty blocks are left out), each
/// block's value its weighted mean, sd(block values) / sqrt(non-empty blocks). Mean 0 and error 0
/// for no samples, x and w of different lengths or a total weight <= 0; error 0 for fewer than two
/// non-empty blocks.
[[nodiscard]] BlockAverage weighted_fixed_block_average(std::span<const double> x,
                                                        std::span<const double> w,
                                                        std::size_t blocks);

}  // namespace shearrev::signal
