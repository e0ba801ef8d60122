#include "calibration/newtonian.hpp"

#include <algorithm>
#include <cmath>
#include <span>

#include "core/check.hpp"
#include "signal/motion.hpp"
#include "signal/statistics.hpp"

namespace shearrev::calibration {

Status NewtonianFitOptions::validate() const {
  if (!(standard_viscosity_Pa_s > 0.0) || !std::isfinite(standard_viscosity_Pa_s)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "standard viscosity {} Pa s; expected a positive viscosity",
                      standard_viscosity_Pa_s);
  }
  SHEARREV_RETURN_IF_ERROR(calibration.validate());
  SHEARREV_RETURN_IF_ERROR(legs.validate());
  if (!(skip_after_reversal_fraction >= 0.0 && skip_before_reversal_fraction >= 0.0 &&
        skip_after_reversal_fraction + skip_before_reversal_fraction < 0.9)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "skip fractions {} after and {} before each reversal; expected both >= 0 "
                      "with a sum < 0.9",
                      skip_after_reversal_fraction, skip_before_reversal_fraction);
  }
  if (!(min_skip_s >= 0.0) || !(skip_time_constants >= 0.0) || !std::isfinite(min_skip_s) ||
      !std::isfinite(skip_time_constants)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "min_skip_s = {}, skip_time_constants = {}; expected finite values >= 0",
                      min_skip_s, skip_time_constants);
  }
  if (min_leg_samples < 2) {
    return make_error(ErrorCode::kInvalidArgument, "min_leg_samples = {}; expected >= 2",
                      min_leg_samples);
  }
  return Status::ok();
}

std::string NewtonianFit::brief_report() const {
  std::string out;
  out += fmt::format("torque gain   {:.6e} +- {:.2e} N m/V ({:.3g} %)\n", gain_N_m_per_V,
                     gain_stderr, 100.0 * gain_stderr / gain_N_m_per_V);
  out += fmt::format("torque offset {:.6e} +- {:.2e} V", offset_V, offset_stderr);
  if (baseline_offset_V) out += fmt::format(" (rest baseline {:.6e} V)", *baseline_offset_V);
  out += "\n";
  out += fmt::format(
      "residual rms  {:.3e} V ({:.3g} % of the signal); leg means reduced chi2 "
      "{:.3g} with {} dof{}\n",
      residual_rms_V, 100.0 * relative_residual, reduced_chi2, degrees_of_freedom,
      covariance_scaled ? " (errors scaled by sqrt(chi2))" : "");
  out += fmt::format("legs used     {} ({} positive, {} negative rate), {} samples", legs.size(),
                     legs_positive, legs_negative, samples_used);
  if (drift_removed) out += fmt::format("; drift {:.3e} V/s removed", drift_V_per_s);
  out += "\n";
  return out;
}

Expected<NewtonianFit> fit_newtonian_standard(const Block& block, const InstrumentProfile& profile,
                                              std::string_view file,
                                              const NewtonianFitOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (profile.direct) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: profile '{}' is in the direct form (stress column '{}'); a torque gain "
                      "can only be calibrated for a voltage-form profile",
                      file, profile.source_path, profile.direct_channels.stress_column);
  }
  // Calibrate the strain (and validate the channels) with a zero numeric torque offset: the
  // offset is what we fit, so a missing rest baseline must not stop us here.
  // Likewise for the strain: only its slope matters (calibrate_block still zeroes it at rest).
  InstrumentProfile work = profile;
  work.torque.offset = Offset{.automatic = false, .volts = 0.0};
  work.strain.offset = Offset{.automatic = false, .volts = 0.0};
  CalibrationOptions calibration = options.calibration;
  calibration.remove_drift = false;
  SHEARREV_ASSIGN_OR_RETURN(CalibratedTrace trace, calibrate_block(block, work, file, calibration));
  const TimeAxis t = trace.time_s;
  const std::size_t n = t.size();
  // calibrate_block checked the torque channel: present, decoded, finite, same length.
  const Channel* torque_channel = block.find_channel(profile.torque.column);
  SHEARREV_CHECK(torque_channel != nullptr && torque_channel->samples.size() == n,
                 "calibrate_block accepted the torque channel");
  std::vector<double> volts = torque_channel->samples;

  NewtonianFit fit;
  fit.standard_viscosity_Pa_s = options.standard_viscosity_Pa_s;
  fit.stress_per_torque_Pa_per_N_m = profile.geometry.stress_per_torque();
  if (trace.has_baseline_before) {
    const double t0 = signal::mean(t.first(trace.baseline_before_end));
    const double v0 = signal::mean(std::span<const double>(volts).first(trace.baseline_before_end));
    if (options.calibration.remove_drift && trace.has_baseline_after) {
      const std::span<const double> after =
          std::span<const double>(volts).subspan(trace.baseline_after_begin);
      const double t1 = signal::mean(t.subspan(trace.baseline_after_begin));
      fit.drift_V_per_s = (signal::mean(after) - v0) / (t1 - t0);
      for (std::size_t k = 0; k < n; ++k) volts[k] -= fit.drift_V_per_s * (t[k] - t0);
      fit.drift_removed = true;
    }
    fit.baseline_offset_V = v0;
  }

  auto motion = signal::find_motion(t, trace.strain, options.calibration.motion);
  if (!motion) return motion.error().with_context(fmt::format("{}: strain", file));
  auto segmentation = signal::segment_triangle(t, trace.strain, *motion, options.legs);
  if (!segmentation) {
    return segmentation.error().with_context(
        fmt::format("{}: block '{}': channel '{}'", file, block.name, profile.strain.column));
  }

  const double skip_lag =
      std::max(options.min_skip_s, options.skip_time_constants * profile.torque.time_constant_s);
  const double stress_per_torque = fit.stress_per_torque_Pa_per_N_m;
  for (const signal::Leg& leg : segmentation->legs) {
    const double duration = leg.end_time_s - leg.start_time_s;
    const double from =
        leg.start_time_s + std::max(skip_lag, options.skip_after_reversal_fraction * duration);
    const double to = leg.end_time_s - options.skip_before_reversal_fraction * duration;
    if (!(to > from)) continue;
    const auto lo =
        static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), from) - t.begin());
    const auto hi = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), to) - t.begin());
    const std::size_t begin = std::max(lo, leg.begin_index);
    const std::size_t end = std::min(hi, leg.end_index);
    if (end < begin + options.min_leg_samples || leg.rate == 0.0) continue;
    const std::span<const double> v = std::span<const double>(volts).subspan(begin, end - begin);
    const signal::BlockAverage avg = signal::block_average(v);
    NewtonianLeg used;
    used.begin_index = begin;
    used.end_index = end;
    used.rate_1_per_s = leg.rate;
    used.true_torque_N_m = options.standard_viscosity_Pa_s * leg.rate / stress_per_torque;
    used.mean_V = avg.mean;
    // A leg whose samples are all equal (heavily quantised, noiseless) still carries the
    // resolution of one sample: floor the error at a tiny fraction of |V| so weights stay finite.
    used.mean_V_stderr =
        std::max({avg.standard_error, avg.naive_stderr, 1e-12 * std::max(1.0, std::abs(avg.mean))});
    fit.legs.push_back(used);
    (leg.rate > 0 ? fit.legs_positive : fit.legs_negative) += 1;
  }
  if (fit.legs_positive == 0 || fit.legs_negative == 0) {
    return make_error(ErrorCode::kNotFound,
                      "{}: block '{}': the Newtonian fit needs steady legs of both rate signs "
                      "(found {} positive and {} negative with at least {} steady samples); "
                      "expected a triangle protocol with at least one reversal",
                      file, block.name, fit.legs_positive, fit.legs_negative,
                      options.min_leg_samples);
  }

  // Weighted least squares for V = a M + b on the leg means (2 x 2 normal equations, written
  // out: Eigen would add nothing for two parameters).
  double sw = 0.0, swx = 0.0, swy = 0.0, swxx = 0.0, swxy = 0.0;
  for (const NewtonianLeg& leg : fit.legs) {
    const double w = 1.0 / (leg.mean_V_stderr * leg.mean_V_stderr);
    sw += w;
    swx += w * leg.true_torque_N_m;
    swy += w * leg.mean_V;
    swxx += w * leg.true_torque_N_m * leg.true_torque_N_m;
    swxy += w * leg.true_torque_N_m * leg.mean_V;
  }
  const double xm = swx / sw;
  const double sxx = swxx - sw * xm * xm;
  if (!(sxx > 0.0)) {
    return make_error(ErrorCode::kNumerical,
                      "{}: block '{}': the legs' true torques do not differ; cannot separate gain "
                      "and offset",
                      file, block.name);
  }
  const double slope = (swxy - xm * swy) / sxx;
  const double intercept = (swy - slope * swx) / sw;
  double var_slope = 1.0 / sxx;
  double var_intercept = 1.0 / sw + xm * xm / sxx;
  double cov = -xm / sxx;
  double chi2 = 0.0;
  for (NewtonianLeg& leg : fit.legs) {
    leg.residual_V = leg.mean_V - (slope * leg.true_torque_N_m + intercept);
    chi2 += leg.residual_V * leg.residual_V / (leg.mean_V_stderr * leg.mean_V_stderr);
  }
  fit.degrees_of_freedom = fit.legs.size() - 2;
  fit.reduced_chi2 =
      fit.degrees_of_freedom > 0 ? chi2 / static_cast<double>(fit.degrees_of_freedom) : 0.0;
  if (fit.degrees_of_freedom > 0 && fit.reduced_chi2 > 1.0) {
    var_slope *= fit.reduced_chi2;
    var_intercept *= fit.reduced_chi2;
    cov *= fit.reduced_chi2;
    fit.covariance_scaled = true;
  }
  if (!(slope > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': torque channel '{}' falls as the true torque rises (slope "
                      "{:.3g} V per N m); expected a positive gain: wrong column or inverted sign",
                      file, block.name, profile.torque.column, slope);
  }
  fit.gain_N_m_per_V = 1.0 / slope;
  fit.gain_stderr = std::sqrt(var_slope) / (slope * slope);  // delta method for 1/slope
  fit.offset_V = intercept;
  fit.offset_stderr = std::sqrt(var_intercept);
  // corr(1/a, b) = -corr(a, b) to first order.
  fit.gain_offset_correlation = -cov / std::sqrt(var_slope * var_intercept);

  double ssr = 0.0, signal2 = 0.0;
  for (const NewtonianLeg& leg : fit.legs) {
    const double model = slope * leg.true_torque_N_m + intercept;
    for (std::size_t k = leg.begin_index; k < leg.end_index; ++k) {
      const double r = volts[k] - model;
      ssr += r * r;
    }
    signal2 += static_cast<double>(leg.end_index - leg.begin_index) *
               (slope * leg.true_torque_N_m) * (slope * leg.true_torque_N_m);
    fit.samples_used += leg.end_index - leg.begin_index;
  }
  fit.residual_rms_V = std::sqrt(ssr / static_cast<double>(fit.samples_used));
  fit.relative_residual =
      fit.residual_rms_V / std::sqrt(signal2 / static_cast<double>(fit.samples_used));

  if (fit.baseline_offset_V) {
    const double diff = fit.offset_V - *fit.baseline_offset_V;
    const double tolerance =
        5.0 * fit.offset_stderr +
        3.0 * fit.residual_rms_V / std::sqrt(static_cast<double>(trace.baseline_before_end));
    if (std::abs(diff) > tolerance) {
      fit.warnings.push_back(fmt::format(
          "{}: block '{}': the fitted torque offset {:.6g} V differs from the rest baseline "
          "{:.6g} V by {:.3g} V ({:.1f} standard errors): the response may be non-linear, or "
          "the standard not Newtonian at these rates",
          file, block.name, fit.offset_V, *fit.baseline_offset_V, diff,
          fit.offset_stderr > 0 ? std::abs(diff) / fit.offset_stderr : 0.0));
    }
  }
  if (fit.relative_residual > 0.05) {
    fit.warnings.push_back(fmt::format(
        "{}: block '{}': the residual rms is {:.3g} % of the signal; check the standard's "
        "viscosity and the torque range",
        file, block.name, 100.0 * fit.relative_residual));
  }
  if (fit.degrees_of_freedom == 0) {
    fit.warnings.push_back(fmt::format(
        "{}: block '{}': only two steady legs; the errors rest on the within-leg scatter alone "
        "(use more reversals for a between-leg check)",
        file, block.name));
  }
  // calibrate_block's warnings are about the stress of the zero-offset work profile, which this
  // fit replaces, so they are not passed on.
  return fit;
}

InstrumentProfile derive_profile(const InstrumentProfile& old, const NewtonianFit& fit,
                                 std::string valid_from, std::string derived_from,
                                 bool keep_auto_offset) {
  InstrumentProfile p = old;
  p.version = old.version + 1;
  p.valid_from = std::move(valid_from);
  p.derived_from = std::move(derived_from);
  p.source_path.clear();
  p.torque.gain_N_m_per_V = fit.gain_N_m_per_V;
  p.torque.offset = keep_auto_offset ? Offset{.automatic = true, .volts = 0.0}
                                     : Offset{.automatic = false, .volts = fit.offset_V};
  return p;
}

}  // namespace shearrev::calibration
