#include "calibration/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "signal/statistics.hpp"

namespace shearrev::calibration {
namespace {

const char* describe_non_finite(double v) {
  if (std::isnan(v)) return "NaN";
  return v > 0 ? "+inf" : "-inf";
}

Status check_finite(const Block& block, const Channel& c, std::string_view file) {
  for (std::size_t k = 0; k < c.samples.size(); ++k) {
    if (!std::isfinite(c.samples[k])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': channel '{}' sample {} is {}; expected a finite number",
                        file, block.name, c.name, k, describe_non_finite(c.samples[k]));
    }
  }
  return Status::ok();
}

Expected<const Channel*> decoded_channel(const Block& block, std::string_view name,
                                         std::string_view file) {
  SHEARREV_ASSIGN_OR_RETURN(const Channel* c, require_channel(block, name, file));
  if (!c->decoded) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': channel '{}' was not decoded; expected the reader to be "
                      "asked for it (calibration::required_channels)",
                      file, block.name, c->name);
  }
  return c;
}

// Median of |x| over [begin, end), from at most ~4096 strided samples (a scale, not a statistic
// to report, so a subset is plenty and keeps 10^7-sample files cheap).
double typical_magnitude(std::span<const double> x, std::size_t begin, std::size_t end) {
  if (end <= begin) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, (end - begin) / 4096);
  std::vector<double> v;
  v.reserve((end - begin) / stride + 1);
  for (std::size_t i = begin; i < end; i += stride) v.push_back(std::abs(x[i]));
  return signal::median(v);
}

}  // namespace

Status CalibrationOptions::validate() const {
  SHEARREV_RETURN_IF_ERROR(motion.validate());
  if (!(drift_warning_fraction > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "calibration.drift_warning_fraction = {}; expected > 0",
                      drift_warning_fraction);
  }
  if (!(resolution_warning_fraction > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "calibration.resolution_warning_fraction = {}; expected > 0",
                      resolution_warning_fraction);
  }
  return Status::ok();
}

std::vector<std::string> required_channels(const InstrumentProfile& profile) {
  std::vector<std::string> names;
  if (profile.direct) {
    names = {profile.direct_channels.stress_column, profile.direct_channels.strain_column};
  } else {
    names = {profile.torque.column, profile.strain.column};
  }
  if (!profile.time_column.empty()) names.push_back(profile.time_column);
  return names;
}

double quantisation_step(std::span<const double> x) {
  if (x.size() < 2) return 0.0;
  constexpr std::size_t kMaxSamples = 65536;
  const std::size_t stride = (x.size() + kMaxSamples - 1) / kMaxSamples;
  std::vector<double> v;
  v.reserve(x.size() / stride + 1);
  double largest = 0.0;
  for (std::size_t i = 0; i < x.size(); i += stride) {
    v.push_back(x[i]);
    largest = std::max(largest, std::abs(x[i]));
  }
  std::sort(v.begin(), v.end());
  // Values closer than this are the same level seen through floating-point rounding (text files
  // with 10 significant digits, scaled integers).
  const double same_level = 1e-9 * largest;
  std::vector<double> gaps;
  gaps.reserve(v.size());
  for (std::size_t i = 1; i < v.size(); ++i) {
    const double d = v[i] - v[i - 1];
    if (d > same_level) gaps.push_back(d);
  }
  if (gaps.empty()) return 0.0;
  // On an ADC lattice nearly every gap inside the noise band is one step and the rarer gaps in
  // the tails are multiples of it; a low percentile picks the step without being fooled by a
  // few near-duplicate levels.
  const auto k = gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 10);
  std::nth_element(gaps.begin(), k, gaps.end());
  return *k;
}

Expected<CalibratedTrace> calibrate_block(const Block& block, const InstrumentProfile& profile,
                                          std::string_view file,
                                          const CalibrationOptions& options) {
  CalibratedTrace trace;
  SHEARREV_RETURN_IF_ERROR(calibrate_block_into(block, profile, file, options, trace));
  return trace;
}

namespace {

// The calibration; with `owned` (the same block, writable), the stress and strain channels'
// sample vectors are taken over and transformed in place (calibrate_block_consuming).
Status calibrate_impl(const Block& block, Block* owned, const InstrumentProfile& profile,
                      std::string_view file, const CalibrationOptions& options,
                      CalibratedTrace& trace) {
  {
    // Start from a clean result but keep the sample vectors' capacity.
    std::vector<double> time = trace.time_s.release_storage();
    std::vector<double> stress = std::move(trace.stress_Pa);
    std::vector<double> strain = std::move(trace.strain);
    trace = CalibratedTrace{};
    time.clear();
    trace.time_s = std::move(time);
    trace.stress_Pa = std::move(stress);
    trace.strain = std::move(strain);
    trace.stress_Pa.clear();
    trace.strain.clear();
  }
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (Status s = profile.validate(); !s) {
    return s.error().with_context(fmt::format("{}: profile '{}'", file, profile.source_path));
  }
  const bool direct = profile.direct;
  const std::string& stress_name =
      direct ? profile.direct_channels.stress_column : profile.torque.column;
  const std::string& strain_name =
      direct ? profile.direct_channels.strain_column : profile.strain.column;
  SHEARREV_ASSIGN_OR_RETURN(const Channel* stress_channel,
                            decoded_channel(block, stress_name, file));
  SHEARREV_ASSIGN_OR_RETURN(const Channel* strain_channel,
                            decoded_channel(block, strain_name, file));
  const std::size_t n = strain_channel->samples.size();
  if (stress_channel->samples.size() != n) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': channel '{}' has {} samples but channel '{}' has {}; "
                      "expected equal lengths",
                      file, block.name, stress_channel->name, stress_channel->samples.size(),
                      strain_channel->name, n);
  }
  if (n < kMinCalibrationSamples) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': {} samples in channel '{}'; calibration needs at least {}",
                      file, block.name, n, strain_channel->name, kMinCalibrationSamples);
  }

  // The profile's time column, unless the file has none and carries a uniform time base
  // instead (shearrev's compact calibrated.h5 writes the time that way).
  const bool has_time_base = strain_channel->time_base && strain_channel->time_base->dt_s > 0.0 &&
                             std::isfinite(strain_channel->time_base->dt_s);
  const bool use_time_column =
      !profile.time_column.empty() &&
      (block.find_channel(profile.time_column) != nullptr || !has_time_base);
  if (use_time_column) {
    SHEARREV_ASSIGN_OR_RETURN(const Channel* tc, decoded_channel(block, profile.time_column, file));
    if (tc->samples.size() != n) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': time channel '{}' has {} samples but channel '{}' has {}",
                        file, block.name, tc->name, tc->samples.size(), strain_channel->name, n);
    }
    SHEARREV_RETURN_IF_ERROR(check_finite(block, *tc, file));
    std::vector<double> stored = trace.time_s.release_storage();
    stored.assign(tc->samples.begin(), tc->samples.end());
    trace.time_s = std::move(stored);
  } else if (has_time_base) {
    // Uniform sampling: the times are computed on access, as core::sample_times computes them
    // (t0 + k dt), not stored (80 MB of fresh memory for 10^7 samples).
    const TimeBase tb = *strain_channel->time_base;
    trace.time_s = SampleTimes::uniform(tb, n);
    if (!std::isfinite(trace.time_s.back()) || !std::isfinite(tb.t0_s)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': channel '{}' has time base t0 = {} s, dt = {} s; expected "
                        "finite times",
                        file, block.name, strain_channel->name, tb.t0_s, tb.dt_s);
    }
  } else {
    SHEARREV_ASSIGN_OR_RETURN(std::vector<double> stored,
                              sample_times(block, *strain_channel, file));
    for (std::size_t k = 0; k < n; ++k) {
      if (!std::isfinite(stored[k])) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: block '{}': the time of sample {} of channel '{}' is {}; expected "
                          "a finite time",
                          file, block.name, k, strain_channel->name,
                          describe_non_finite(stored[k]));
      }
    }
    trace.time_s = std::move(stored);
  }
  const TimeAxis t = trace.time_s;
  if (!t.certainly_increasing()) {
    for (std::size_t k = 1; k < n; ++k) {
      if (!(t[k] > t[k - 1])) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: block '{}': sample times do not increase at sample {} ({} s after "
                          "{} s); expected strictly increasing times",
                          file, block.name, k, t[k], t[k - 1]);
      }
    }
  }
  SHEARREV_RETURN_IF_ERROR(check_finite(block, *stress_channel, file));
  SHEARREV_RETURN_IF_ERROR(check_finite(block, *strain_channel, file));

  const std::span<const double> raw_stress = stress_channel->samples;
  const std::span<const double> raw_strain = strain_channel->samples;
  auto motion = signal::find_motion(t, raw_strain, options.motion);
  if (!motion) {
    return motion.error().with_context(
        fmt::format("{}: block '{}': channel '{}'", file, block.name, strain_channel->name));
  }
  const signal::MotionWindow& w = *motion;
  trace.motion_start_index = w.start_index;
  trace.motion_end_index = w.end_index;
  trace.motion_start_time_s = w.start_time_s;
  trace.motion_end_time_s = w.end_time_s;
  trace.has_baseline_before = w.baseline_before;
  trace.has_baseline_after = w.baseline_after;
  trace.baseline_before_end = w.baseline_before ? w.baseline_before_end : 0;
  trace.baseline_after_begin = w.baseline_after ? w.baseline_after_begin : n;

  auto no_baseline = [&](std::string_view key) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': {} = \"auto\" in profile '{}' needs a quiescent baseline "
                      "before motion, but motion starts at t = {:.6g} s (sample {}) without one "
                      "(at least {} resting samples and {} s); give a numeric offset",
                      file, block.name, key, profile.source_path, w.start_time_s, w.start_index,
                      options.motion.min_baseline_samples, options.motion.min_baseline_s);
  };
  const std::span<const double> before = raw_stress.first(trace.baseline_before_end);

  // Stress offset (in the raw unit: V, or Pa in the direct form) and scale.
  double stress_offset = 0.0;
  bool stress_offset_applies = true;
  if (direct) {
    trace.stress_per_volt_Pa = 1.0;
    trace.strain_per_volt = 1.0;
    stress_offset_applies = profile.direct_channels.stress_offset_given;
    trace.torque_time_constant_s = profile.direct_channels.time_constant_s;
    trace.torque_time_constant_known = profile.direct_channels.time_constant_given ||
                                       profile.direct_channels.time_constant_s > 0.0;
    if (stress_offset_applies) {
      const Offset& o = profile.direct_channels.stress_offset;
      if (o.automatic && !w.baseline_before) return no_baseline("channels.stress.offset_Pa");
      stress_offset = o.automatic ? signal::mean(before) : o.volts;
    }
  } else {
    trace.stress_per_volt_Pa = profile.torque.gain_N_m_per_V * profile.geometry.stress_per_torque();
    trace.strain_per_volt = profile.strain.gain_rad_per_V * profile.geometry.strain_per_angle();
    trace.torque_time_constant_s = profile.torque.time_constant_s;
    trace.torque_time_constant_known =
        profile.torque.time_constant_given || profile.torque.time_constant_s > 0.0;
    const Offset& o = profile.torque.offset;
    if (o.automatic && !w.baseline_before) return no_baseline("channels.torque.offset_V");
    stress_offset = o.automatic ? signal::mean(before) : o.volts;
    if (profile.strain.offset.automatic && !w.baseline_before) {
      return no_baseline("channels.strain.offset_V");
    }
  }

  // Strain: zero at the rest value before motion when there is a baseline, else the profile's
  // offset (direct form: none).
  double strain_offset = 0.0;
  if (w.baseline_before) {
    strain_offset = w.resting_value_before;
  } else if (!direct) {
    strain_offset = profile.strain.offset.volts;
  }
  trace.strain_offset_V = strain_offset;
  trace.stress_resolution_Pa = quantisation_step(raw_stress) * trace.stress_per_volt_Pa;
  trace.strain_resolution = quantisation_step(raw_strain) * trace.strain_per_volt;
  // Linear drift between the two baselines: the line through the baseline means (raw units) at
  // their mean times, so both baselines average to zero after removal.
  double drift_per_s = 0.0;  // raw unit per s
  double drift_t0 = 0.0;
  if (options.remove_drift && stress_offset_applies && w.baseline_before && w.baseline_after) {
    const double v0 = signal::mean(before) - stress_offset;
    drift_t0 = signal::mean(t.first(trace.baseline_before_end));
    const double v1 = signal::mean(raw_stress.subspan(trace.baseline_after_begin)) - stress_offset;
    const double t1 = signal::mean(t.subspan(trace.baseline_after_begin));
    drift_per_s = (v1 - v0) / (t1 - drift_t0);
    stress_offset += v0;  // the offset in effect at the baseline before motion
    trace.drift_removed = true;
    trace.drift_Pa_per_s = drift_per_s * trace.stress_per_volt_Pa;
  }
  const auto stress_of = [&](double raw, double time) {
    return (raw - stress_offset - drift_per_s * (time - drift_t0)) * trace.stress_per_volt_Pa;
  };
  if (owned != nullptr && stress_channel != strain_channel) {
    // In the channels' own storage: no second copy of the samples (the raw spans above, the
    // same storage, are not read after this point).
    std::vector<double>& strain_samples = owned->find_channel(strain_channel->name)->samples;
    std::vector<double>& stress_samples = owned->find_channel(stress_channel->name)->samples;
    for (double& x : strain_samples) x = (x - strain_offset) * trace.strain_per_volt;
    for (std::size_t k = 0; k < n; ++k) stress_samples[k] = stress_of(stress_samples[k], t[k]);
    trace.strain = std::move(strain_samples);
    trace.stress_Pa = std::move(stress_samples);
  } else {
    // One pass per output, without zero-filling first: on 10^7 samples the page faults of the
    // new vectors are already the largest cost.
    trace.strain.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
      trace.strain.push_back((raw_strain[k] - strain_offset) * trace.strain_per_volt);
    }
    trace.stress_Pa.reserve(n);
    for (std::size_t k = 0; k < n; ++k) trace.stress_Pa.push_back(stress_of(raw_stress[k], t[k]));
  }

  trace.torque_offset_V = stress_offset;

  const double typical =
      typical_magnitude(trace.stress_Pa, trace.motion_start_index, trace.motion_end_index);
  if (trace.drift_removed) {
    const double drift_over_motion =
        std::abs(trace.drift_Pa_per_s) * (w.end_time_s - w.start_time_s);
    if (drift_over_motion > options.drift_warning_fraction * typical) {
      trace.warnings.push_back(fmt::format(
          "{}: block '{}': the stress drift removed ({:.3g} Pa over the {:.3g} s of motion) is "
          "{:.0f} % of the typical stress {:.3g} Pa; check for residual stress after motion or "
          "a drifting transducer",
          file, block.name, drift_over_motion, w.end_time_s - w.start_time_s,
          typical > 0.0 ? 100.0 * drift_over_motion / typical : 100.0, typical));
    }
  }
  if (trace.stress_resolution_Pa > options.resolution_warning_fraction * typical) {
    trace.warnings.push_back(fmt::format(
        "{}: block '{}': the stress resolution ({:.3g} Pa per step of channel '{}') is {:.0f} % "
        "of the typical stress {:.3g} Pa; use a more sensitive transducer range or DAQ gain",
        file, block.name, trace.stress_resolution_Pa, stress_channel->name,
        typical > 0.0 ? 100.0 * trace.stress_resolution_Pa / typical : 100.0, typical));
  }
  return Status::ok();
}

}  // namespace

Status calibrate_block_into(const Block& block, const InstrumentProfile& profile,
                            std::string_view file, const CalibrationOptions& options,
                            CalibratedTrace& trace) {
  return calibrate_impl(block, nullptr, profile, file, options, trace);
}

Expected<CalibratedTrace> calibrate_block_consuming(Block& block, const InstrumentProfile& profile,
                                                    std::string_view file,
                                                    const CalibrationOptions& options) {
  CalibratedTrace trace;
  SHEARREV_RETURN_IF_ERROR(calibrate_impl(block, &block, profile, file, options, trace));
  return trace;
}

}  // namespace shearrev::calibration
