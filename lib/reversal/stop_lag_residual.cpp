#include "reversal/stop_lag_residual.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "reversal/local_fits.hpp"
#include "reversal/local_rate.hpp"

namespace shearrev::reversal::detail {

LagResidual stop_lag_residual(TimeAxis t, std::span<const double> stress,
                              std::span<const double> strain, const signal::Leg& last, double tau,
                              std::size_t rate_half, std::size_t smooth_half, double full_rate) {
  LagResidual out;
  const std::size_t n = t.size();
  const double sign = last.rate >= 0.0 ? 1.0 : -1.0;
  LocalRate rate(t, strain, rate_half);
  // From the last sample at full rate (scanning back from the leg's end) for 40 tau, in blocks
  // of 2 tau (at least 4 samples), at most to the end of the trace.
  std::size_t from = last.end_index > 0 ? last.end_index - 1 : 0;
  while (from > last.begin_index && !(sign * rate.at(from) >= full_rate)) --from;
  if (from <= last.begin_index || from < smooth_half) return out;
  const double dt = (t.back() - t.front()) / static_cast<double>(n - 1);
  const std::size_t block = std::max<std::size_t>(4, static_cast<std::size_t>(2.0 * tau / dt));
  constexpr std::size_t kBlocks = 20;
  if (from + kBlocks * block + smooth_half >= n) return out;
  Eigen::MatrixXd x(kBlocks, 3);
  Eigen::VectorXd y(kBlocks);
  const auto smoothed = [&](std::span<const double> v, std::size_t i) {
    return smoothed_strain(t, v, i, smooth_half);  // a centred quadratic of any signal
  };
  for (std::size_t b = 0; b < kBlocks; ++b) {
    const std::size_t i0 = from + b * block;
    const std::size_t i1 = i0 + block;
    double integral = 0.0;
    for (std::size_t i = i0 + 1; i <= i1; ++i) {
      integral += 0.5 * (stress[i] + stress[i - 1]) * (t[i] - t[i - 1]);
    }
    y(static_cast<Eigen::Index>(b)) = integral;
    x(static_cast<Eigen::Index>(b), 0) = smoothed(strain, i1) - smoothed(strain, i0);
    x(static_cast<Eigen::Index>(b), 1) = -(smoothed(stress, i1) - smoothed(stress, i0));
    x(static_cast<Eigen::Index>(b), 2) = t[i1] - t[i0];
  }
  // Columns of very different size: solve the scaled problem by a rank-revealing QR.
  const Eigen::Vector3d scale = x.colwise().norm().transpose().cwiseMax(1e-300);
  const Eigen::MatrixXd xs = x * scale.cwiseInverse().asDiagonal();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(xs);
  if (qr.rank() < 3) return out;
  const Eigen::Vector3d beta = scale.cwiseInverse().asDiagonal() * qr.solve(y);
  const double dof = static_cast<double>(kBlocks) - 3.0;
  const double s2 = (y - x * beta).squaredNorm() / dof;
  const Eigen::Matrix3d cov = s2 * (x.transpose() * x).inverse();
  out.value = beta(1) / tau - 1.0;
  out.standard_error = std::sqrt(std::max(0.0, cov(1, 1))) / tau;
  return out;
}

}  // namespace shearrev::reversal::detail
