#include "reversal/synthetic.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <utility>

namespace shearrev::reversal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// The read-off masks samples whose measured rate is below this fraction of nominal (issue §4).
constexpr double kRateMaskFraction = 0.95;
/// Largest trace we agree to build in memory (per channel).
constexpr double kMaxSamples = 1.0e8;

double recovery(const SyntheticReversalOptions& o, double strain_since_reversal) {
  const double excess = strain_since_reversal - o.recovery_delay_strain;
  if (!(excess > 0.0)) return 0.0;
  return -std::expm1(-excess / o.recovery_strain);
}

/// The noise-free motion and stress of the protocol, as closed-form functions of time.
///
/// The nominal rate is a square wave that switches at T_0 (start), T_1..T_{L-1} (reversals) and
/// T_L (stop), by increments D_j. The actual rate is the superposition of one motor response
/// per switch, D_j * u((t - T_j)), so the strain is the superposition of their exact integrals.
/// A switch whose response has settled contributes D_j * (t - T_j - c) with c = 0 (step, centred
/// linear ramp) or tau (first order); those are summed with prefix sums so that one evaluation
/// costs O(log L) whatever the number of legs.
class ProtocolModel {
 public:
  explicit ProtocolModel(const SyntheticReversalOptions& o) : o_(o) {
    v0_ = o.shear_rate_1_per_s;
    tau_ = o.motor_response == MotorResponse::kStep ? 0.0 : o.motor_lag_s;
    if (tau_ == 0.0) {
      response_ = MotorResponse::kStep;
    } else {
      response_ = o.motor_response;
    }
    const auto legs = static_cast<std::size_t>(o.legs);
    switch_times_.resize(legs + 1);
    increments_.resize(legs + 1);
    switch_times_[0] = o.rest_before_s;
    double previous_rate = 0.0;
    for (std::size_t j = 0; j <= legs; ++j) {
      if (j > 0) {
        switch_times_[j] = switch_times_[j - 1] + (j == 1 ? o.first_leg_s() : o.leg_s());
      }
      const double rate = j == legs ? 0.0 : (j % 2 == 0 ? v0_ : -v0_);
      increments_[j] = rate - previous_rate;
      previous_rate = rate;
    }
    prefix_increment_.assign(legs + 2, 0.0);
    prefix_increment_time_.assign(legs + 2, 0.0);
    for (std::size_t j = 0; j <= legs; ++j) {
      prefix_increment_[j + 1] = prefix_increment_[j] + increments_[j];
      prefix_increment_time_[j + 1] = prefix_increment_time_[j] + increments_[j] * switch_times_[j];
    }
    switch (response_) {
      case MotorResponse::kStep:
        settle_ = 0.0;
        lead_ = 0.0;
        asymptote_shift_ = 0.0;
        break;
      case MotorResponse::kLinearRamp:
        settle_ = 0.5 * tau_;
        lead_ = 0.5 * tau_;
        asymptote_shift_ = 0.0;
        break;
      case MotorResponse::kFirstOrder:
        // exp(-40) ~ 4e-18: the response has settled to double precision.
        settle_ = 40.0 * tau_;
        lead_ = 0.0;
        asymptote_shift_ = tau_;
        break;
    }
    // The velocity crosses zero at a reversal when half the response has happened: at T_j for
    // a step and a centred ramp, at T_j + tau ln 2 for a first-order motor (the previous switch
    // has settled, since legs are at least 20 tau long).
    const double zero_delay =
        response_ == MotorResponse::kFirstOrder ? tau_ * std::numbers::ln2 : 0.0;
    zero_times_.clear();
    origin_strains_.assign(1, 0.0);
    for (std::size_t j = 1; j < legs; ++j) {
      zero_times_.push_back(switch_times_[j] + zero_delay);
      origin_strains_.push_back(strain(zero_times_.back()));
    }
    stop_begin_ = switch_times_[legs] - lead_;
  }

  [[nodiscard]] double v0() const { return v0_; }
  [[nodiscard]] double tau() const { return tau_; }
  [[nodiscard]] MotorResponse response() const { return response_; }
  [[nodiscard]] const std::vector<double>& switch_times() const { return switch_times_; }
  [[nodiscard]] const std::vector<double>& zero_times() const { return zero_times_; }
  /// Where the straight-line asymptotes of the strain meet: T_j shifted by the response lag.
  [[nodiscard]] double line_intersection_time(std::size_t j) const {
    return switch_times_[j] + asymptote_shift_;
  }
  /// Strain where those asymptotes meet (the nominal apex): the origin of gamma in the read-off.
  [[nodiscard]] double line_apex_strain(std::size_t j) const {
    const double t = line_intersection_time(j);
    return t * prefix_increment_[j] - prefix_increment_time_[j] -
           asymptote_shift_ * prefix_increment_[j];
  }
  [[nodiscard]] double stop_time() const { return switch_times_.back(); }
  /// A time after which the motor has certainly come to rest.
  [[nodiscard]] double settled_after_stop() const { return stop_time() + settle_ + 1e-9; }

  [[nodiscard]] double rate(double t) const {
    const std::size_t settled = settled_count(t);
    double r = prefix_increment_[settled];
    for (std::size_t j = settled; j < switch_times_.size(); ++j) {
      const double s = t - switch_times_[j];
      if (s <= -lead_) break;
      r += increments_[j] * unit_rate(s);
    }
    return r;
  }

  [[nodiscard]] double strain(double t) const {
    const std::size_t settled = settled_count(t);
    double x = t * prefix_increment_[settled] - prefix_increment_time_[settled] -
               asymptote_shift_ * prefix_increment_[settled];
    for (std::size_t j = settled; j < switch_times_.size(); ++j) {
      const double s = t - switch_times_[j];
      if (s <= -lead_) break;
      x += increments_[j] * unit_strain(s);
    }
    return x;
  }

  /// Index of the leg the microstructure is in at t: 0 until the first velocity zero, k after
  /// the k-th.
  [[nodiscard]] std::size_t leg_at(double t) const {
    return static_cast<std::size_t>(std::upper_bound(zero_times_.begin(), zero_times_.end(), t) -
                                    zero_times_.begin());
  }

  [[nodiscard]] double strain_since_reversal(double t) const {
    return std::abs(strain(t) - origin_strains_[leg_at(t)]);
  }

  /// Noise-free, transducer-lag-free shear stress [Pa].
  [[nodiscard]] double stress(double t) const {
    const double r = rate(t);
    const double hydrodynamic = o_.eta_H * r;
    double contact = 0.0;
    if (r != 0.0 && o_.eta_C != 0.0) {
      const double magnitude = t < stop_begin_ ? v0_ : std::abs(r);
      const double g = recovery(o_, strain_since_reversal(t));
      contact = std::copysign(o_.eta_C * magnitude * g, r);
    }
    return o_.eta0_Pa_s * (hydrodynamic + contact);
  }

 private:
  /// Number of switches whose response has settled by time t (they form a prefix).
  [[nodiscard]] std::size_t settled_count(double t) const {
    // switch j has settled when t - T_j >= settle_, i.e. T_j <= t - settle_.
    return static_cast<std::size_t>(
        std::upper_bound(switch_times_.begin(), switch_times_.end(), t - settle_) -
        switch_times_.begin());
  }
  /// Response of the velocity to a unit step at s = 0, for s > -lead_ (not settled).
  [[nodiscard]] double unit_rate(double s) const {
    switch (response_) {
      case MotorResponse::kStep:
        return s >= 0.0 ? 1.0 : 0.0;
      case MotorResponse::kLinearRamp:
        return std::clamp(s / tau_ + 0.5, 0.0, 1.0);
      case MotorResponse::kFirstOrder:
        return s > 0.0 ? -std::expm1(-s / tau_) : 0.0;
    }
    return 0.0;
  }
  /// Integral of unit_rate from -infinity to s.
  [[nodiscard]] double unit_strain(double s) const {
    switch (response_) {
      case MotorResponse::kStep:
        return s > 0.0 ? s : 0.0;
      case MotorResponse::kLinearRamp: {
        if (s >= 0.5 * tau_) return s;
        const double u = s + 0.5 * tau_;
        return u > 0.0 ? u * u / (2.0 * tau_) : 0.0;
      }
      case MotorResponse::kFirstOrder:
        return s > 0.0 ? s + tau_ * std::expm1(-s / tau_) : 0.0;
    }
    return 0.0;
  }

  SyntheticReversalOptions o_;
  MotorResponse response_ = MotorResponse::kStep;
  double v0_ = 0.0;
  double tau_ = 0.0;
  double settle_ = 0.0;           ///< time after a switch by which its response has settled
  double lead_ = 0.0;             ///< time before a switch at which its response begins
  double asymptote_shift_ = 0.0;  ///< lag of the settled strain line behind the nominal one
  double stop_begin_ = 0.0;
  std::vector<double> switch_times_;
  std::vector<double> increments_;
  std::vector<double> prefix_increment_;
  std::vector<double> prefix_increment_time_;
  std::vector<double> zero_times_;      ///< velocity zero crossings at the reversals
  std::vector<double> origin_strains_;  ///< strain at the start of each leg's microstructure
};

/// Finds the boundary of a monotone predicate on [a, b] by bisection: pred(a) != pred(b).
template <typename Pred>
double bisect(double a, double b, Pred pred) {
  const bool pa = pred(a);
  for (int i = 0; i < 100 && b - a > 1e-15 * std::max(1.0, std::abs(b)); ++i) {
    const double m = 0.5 * (a + b);
    if (pred(m) == pa) {
      a = m;
    } else {
      b = m;
    }
  }
  return 0.5 * (a + b);
}

/// Ideal read-off over [lo, hi] of strain since reversal `k` (0-based) of the model.
Expected<double> readoff(const ProtocolModel& model, const SyntheticReversalOptions& o,
                         std::size_t k, double lo, double hi) {
  const auto& zeros = model.zero_times();
  if (k >= zeros.size()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "synthetic reversal index {} out of range; the protocol has {} reversals", k,
                      zeros.size());
  }
  if (!(lo >= 0.0 && hi > lo)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "synthetic read-off window [{}, {}]; expected 0 <= lo < hi", lo, hi);
  }
  const double begin = zeros[k];
  const double end = k + 1 < zeros.size() ? zeros[k + 1] : model.settled_after_stop();
  const double v0 = model.v0();
  const double threshold = kRateMaskFraction * v0;
  // The rate magnitude rises to v0 after the reversal and falls at the next switch; it is at
  // full speed half-way between the two zero crossings (or the reversal and the stop).
  const double middle = 0.5 * (begin + std::min(end, model.stop_time()));
  auto fast = [&](double t) { return std::abs(model.rate(t)) >= threshold; };
  if (!fast(middle)) {
    return make_error(ErrorCode::kNumerical, "synthetic leg {} never reaches 95 % of its rate", k);
  }
  const double t_fast_begin = fast(begin) ? begin : bisect(begin, middle, fast);
  const double t_fast_end = fast(end) ? end : bisect(middle, end, fast);
  // The read-off measures gamma from the strain at the intersection of the straight-line fits
  // (issue §4), not from the rounded apex of the measured strain.
  const double origin = model.line_apex_strain(k + 1);
  auto gamma_below = [&model, origin](double hi_strain) {
    return [&model, origin, hi_strain](double t) {
      return std::abs(model.strain(t) - origin) < hi_strain;
    };
  };
  auto below_lo = gamma_below(lo);
  auto below_hi = gamma_below(hi);
  const double t_lo =
      below_lo(begin) ? (below_lo(end) ? end : bisect(begin, end, below_lo)) : begin;
  const double t_hi = below_hi(end) ? end : bisect(begin, end, below_hi);
  const double a = std::max(t_lo, t_fast_begin);
  const double b = std::min(t_hi, t_fast_end);
  if (!(b > a)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "synthetic read-off window [{}, {}] holds no sample at full rate after "
                      "reversal {}",
                      lo, hi, k);
  }
  // Composite Simpson; the integrand is smooth apart from kinks (ramp ends, gamma_d), where the
  // error is O(h^2) over one interval: with 4096 intervals it is far below any test tolerance.
  constexpr int kIntervals = 4096;
  const double h = (b - a) / kIntervals;
  const double sign = model.rate(0.5 * (a + b)) >= 0.0 ? 1.0 : -1.0;
  auto eta = [&](double t) { return sign * model.stress(t) / (v0 * o.eta0_Pa_s); };
  double sum = eta(a) + eta(b);
  for (int i = 1; i < kIntervals; ++i) sum += (i % 2 == 1 ? 4.0 : 2.0) * eta(a + i * h);
  return sum * h / 3.0 / (b - a);
}

/// Standard normal deviates from a 64-bit Mersenne Twister by Box–Muller, written out because
/// std::normal_distribution differs between standard libraries (see the header).
class NormalSource {
 public:
  explicit NormalSource(std::uint64_t seed) : engine_(seed) {}
  double next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = uniform_open_closed();
    const double u2 = uniform_open_closed();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double phase = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(phase);
    has_spare_ = true;
    return r * std::cos(phase);
  }

 private:
  double uniform_open_closed() {  // (0, 1], 53 random bits
    return static_cast<double>((engine_() >> 11) + 1) * 0x1.0p-53;
  }
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// Stationary AR(1) noise e_k = phi e_{k-1} + sqrt(1 - phi^2) rms w_k, started in equilibrium.
class Ar1Noise {
 public:
  Ar1Noise(double rms, double phi)
      : rms_(rms), phi_(phi), innovation_(std::sqrt(1.0 - phi * phi)) {}
  double next(double w) {
    state_ = started_ ? phi_ * state_ + innovation_ * rms_ * w : rms_ * w;
    started_ = true;
    return state_;
  }

 private:
  double rms_, phi_, innovation_;
  double state_ = 0.0;
  bool started_ = false;
};

std::string number(double v) { return fmt::format("{}", v); }

Status check_profile(const calibration::InstrumentProfile& p) {
  if (p.direct) {
    return make_error(ErrorCode::kUnsupported,
                      "profile '{}': synth needs a voltage profile ([channels.torque] and "
                      "[channels.strain] with gains), not the direct stress/strain form",
                      p.source_path.empty() ? p.name : p.source_path);
  }
  SHEARREV_RETURN_IF_ERROR(p.geometry.validate());
  const std::string where = p.source_path.empty() ? p.name : p.source_path;
  if (!(p.torque.gain_N_m_per_V > 0.0) || !std::isfinite(p.torque.gain_N_m_per_V)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "profile '{}': channels.torque.gain_N_m_per_V = {}; expected > 0", where,
                      p.torque.gain_N_m_per_V);
  }
  if (!(p.strain.gain_rad_per_V > 0.0) || !std::isfinite(p.strain.gain_rad_per_V)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "profile '{}': channels.strain.gain_rad_per_V = {}; expected > 0", where,
                      p.strain.gain_rad_per_V);
  }
  if (!(p.torque.time_constant_s >= 0.0) || !std::isfinite(p.torque.time_constant_s)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "profile '{}': channels.torque.time_constant_s = {}; expected >= 0", where,
                      p.torque.time_constant_s);
  }
  if (p.torque.column.empty() || p.strain.column.empty() || p.torque.column == p.strain.column) {
    return make_error(ErrorCode::kInvalidArgument,
                      "profile '{}': torque and strain columns must be two different, non-empty "
                      "names (got '{}' and '{}')",
                      where, p.torque.column, p.strain.column);
  }
  return Status::ok();
}

}  // namespace

std::string motor_response_name(MotorResponse response) {
  switch (response) {
    case MotorResponse::kStep:
      return "step";
    case MotorResponse::kLinearRamp:
      return "linear";
    case MotorResponse::kFirstOrder:
      return "first_order";
  }
  return "unknown";
}

double SyntheticReversalOptions::first_leg_s() const {
  return (centred ? 0.5 : 1.0) * strain_amplitude / shear_rate_1_per_s;
}
double SyntheticReversalOptions::leg_s() const { return strain_amplitude / shear_rate_1_per_s; }

Status SyntheticReversalOptions::validate() const {
  auto bad = [](std::string_view field, double value, std::string_view rule) {
    return make_error(ErrorCode::kInvalidArgument, "synth option {} = {}; expected {}", field,
                      value, rule);
  };
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  auto finite_pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!finite_nonneg(rest_before_s)) return bad("rest_before_s", rest_before_s, ">= 0 s");
  if (!finite_nonneg(rest_after_s)) return bad("rest_after_s", rest_after_s, ">= 0 s");
  if (!finite_pos(strain_amplitude)) return bad("strain_amplitude", strain_amplitude, "> 0");
  if (!finite_pos(shear_rate_1_per_s)) {
    return bad("shear_rate_1_per_s", shear_rate_1_per_s, "> 0 1/s");
  }
  if (legs < 1 || legs > 10000) return bad("legs", legs, "1 <= legs <= 10000");
  if (!finite_pos(sample_rate_hz)) return bad("sample_rate_hz", sample_rate_hz, "> 0 Hz");
  if (!finite_pos(eta0_Pa_s)) return bad("eta0_Pa_s", eta0_Pa_s, "> 0 Pa s");
  if (!finite_pos(eta_H)) return bad("eta_H", eta_H, "> 0");
  if (!finite_nonneg(eta_C)) return bad("eta_C", eta_C, ">= 0");
  if (!finite_nonneg(recovery_delay_strain)) {
    return bad("recovery_delay_strain", recovery_delay_strain, ">= 0");
  }
  if (!finite_pos(recovery_strain)) return bad("recovery_strain", recovery_strain, "> 0");
  if (!std::isfinite(temperature_C)) return bad("temperature_C", temperature_C, "a finite number");
  if (!finite_nonneg(motor_lag_s)) return bad("motor_lag_s", motor_lag_s, ">= 0 s");
  const double shortest_leg = legs > 1 ? std::min(first_leg_s(), leg_s()) : first_leg_s();
  if (motor_response != MotorResponse::kStep && motor_lag_s > 0.05 * shortest_leg) {
    return bad("motor_lag_s", motor_lag_s,
               fmt::format("at most 5 % of the shortest leg ({} s)", shortest_leg));
  }
  if (motor_response != MotorResponse::kStep && rest_before_s < motor_lag_s) {
    return bad("rest_before_s", rest_before_s,
               fmt::format("at least motor_lag_s = {} s", motor_lag_s));
  }
  if (!std::isfinite(torque_offset_V)) return bad("torque_offset_V", torque_offset_V, "finite");
  if (!std::isfinite(strain_offset_V)) return bad("strain_offset_V", strain_offset_V, "finite");
  if (!std::isfinite(torque_drift_V_per_s)) {
    return bad("torque_drift_V_per_s", torque_drift_V_per_s, "finite");
  }
  if (!finite_nonneg(mains_hum_V)) return bad("mains_hum_V", mains_hum_V, ">= 0 V");
  if (!finite_pos(mains_frequency_hz)) {
    return bad("mains_frequency_hz", mains_frequency_hz, "> 0 Hz");
  }
  if (!std::isfinite(mains_phase_rad)) return bad("mains_phase_rad", mains_phase_rad, "finite");
  if (!finite_nonneg(torque_noise_V)) return bad("torque_noise_V", torque_noise_V, ">= 0 V");
  if (!finite_nonneg(strain_noise_V)) return bad("strain_noise_V", strain_noise_V, ">= 0 V");
  if (!(noise_ar1 >= 0.0 && noise_ar1 < 1.0)) return bad("noise_ar1", noise_ar1, "0 <= phi < 1");
  if (adc_bits < 2 || adc_bits > 32) return bad("adc_bits", adc_bits, "2 <= bits <= 32");
  if (!finite_pos(adc_range_V)) return bad("adc_range_V", adc_range_V, "> 0 V");
  const double duration = rest_before_s + first_leg_s() + (legs - 1) * leg_s() + rest_after_s;
  if (!(duration * sample_rate_hz + 1.0 <= kMaxSamples)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "synth protocol of {} s at {} Hz needs {:.3g} samples per channel; at most "
                      "{:.0g} are supported",
                      duration, sample_rate_hz, duration * sample_rate_hz + 1.0, kMaxSamples);
  }
  return Status::ok();
}

double model_relative_viscosity(const SyntheticReversalOptions& options,
                                double strain_since_reversal) {
  return options.eta_H + options.eta_C * recovery(options, strain_since_reversal);
}

double model_window_mean(const SyntheticReversalOptions& o, double lo, double hi) {
  // integral of g over [a', hi] with a' = max(lo, gamma_d):
  //   (hi - a') - gamma_c (exp(-(a' - gamma_d)/gamma_c) - exp(-(hi - gamma_d)/gamma_c))
  const double gd = o.recovery_delay_strain;
  const double gc = o.recovery_strain;
  double integral = 0.0;
  if (hi > gd) {
    const double a = std::max(lo, gd);
    integral = (hi - a) - gc * (std::exp(-(a - gd) / gc) - std::exp(-(hi - gd) / gc));
  }
  return o.eta_H + o.eta_C * integral / (hi - lo);
}

Expected<double> ideal_window_readoff(const SyntheticReversalOptions& options,
                                      std::size_t reversal_index, double lo, double hi) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  const ProtocolModel model(options);
  return readoff(model, options, reversal_index, lo, hi);
}

namespace {

// Step 1 of synthesize_reversal: the truth that does not depend on the samples: the profile's
// scales, the protocol's motion and reversal times, and the ideal read-off per reversal (the leg
// strain for the steady window is the strain between this reversal's apex and the next one, or
// the final rest) and of the material.
Expected<SyntheticTruth> protocol_truth(const SyntheticReversalOptions& o,
                                        const calibration::InstrumentProfile& profile,
                                        const ProtocolModel& model) {
  SyntheticTruth truth;
  truth.options = o;
  truth.profile_name = profile.name;
  truth.profile_source = profile.source_path;
  truth.stress_per_torque_Pa_per_N_m = profile.geometry.stress_per_torque();
  truth.strain_per_angle_1_per_rad = profile.geometry.strain_per_angle();
  truth.torque_gain_N_m_per_V = profile.torque.gain_N_m_per_V;
  truth.strain_gain_rad_per_V = profile.strain.gain_rad_per_V;
  truth.torque_time_constant_s = o.transducer_lag ? profile.torque.time_constant_s : 0.0;
  truth.eta0_Pa_s = o.eta0_Pa_s;
  truth.shear_rate_1_per_s = o.shear_rate_1_per_s;
  truth.eta_H = o.eta_H;
  truth.eta_C = o.eta_C;
  truth.eta_inf = model_relative_viscosity(o, o.strain_amplitude);

  const std::size_t legs = static_cast<std::size_t>(o.legs);
  truth.motion_start_s = model.line_intersection_time(0);
  truth.motion_end_s = model.line_intersection_time(legs);
  for (std::size_t j = 1; j < legs; ++j) {
    truth.reversal_times_s.push_back(model.line_intersection_time(j));
    truth.reversal_shear_rates_1_per_s.push_back(j % 2 == 0 ? o.shear_rate_1_per_s
                                                            : -o.shear_rate_1_per_s);
  }
  truth.velocity_zero_times_s = model.zero_times();

  const std::size_t reversals = truth.reversal_times_s.size();
  double sum_h = 0.0, sum_inf = 0.0;
  for (std::size_t k = 0; k < reversals; ++k) {
    SHEARREV_ASSIGN_OR_RETURN(const double eta_h, readoff(model, o, k, truth.hydrodynamic_window_lo,
                                                          truth.hydrodynamic_window_hi));
    // Between the line apexes (or the apex and the stop's line intersection with the final
    // rest): exactly A.
    const double leg_strain =
        std::abs(model.line_apex_strain(k + 2) - model.line_apex_strain(k + 1));
    SHEARREV_ASSIGN_OR_RETURN(
        const double eta_inf,
        readoff(model, o, k, (1.0 - truth.steady_window_fraction) * leg_strain, leg_strain));
    truth.eta_H_window_per_reversal.push_back(eta_h);
    truth.eta_inf_window_per_reversal.push_back(eta_inf);
    truth.eta_C_window_per_reversal.push_back(eta_inf - eta_h);
    sum_h += eta_h;
    sum_inf += eta_inf;
  }
  truth.eta_H_material =
      model_window_mean(o, truth.hydrodynamic_window_lo, truth.hydrodynamic_window_hi);
  truth.eta_inf_material = model_window_mean(
      o, (1.0 - truth.steady_window_fraction) * o.strain_amplitude, o.strain_amplitude);
  truth.eta_C_material = truth.eta_inf_material - truth.eta_H_material;
  if (reversals > 0) {
    truth.eta_H_window = sum_h / static_cast<double>(reversals);
    truth.eta_inf_window = sum_inf / static_cast<double>(reversals);
    truth.eta_C_window = truth.eta_inf_window - truth.eta_H_window;
  } else {
    truth.eta_H_window = truth.eta_inf_window = truth.eta_C_window = kNaN;
  }
  return truth;
}

// The torque and strain channels in volts, sample by sample.
struct VoltageTraces {
  std::vector<double> torque, strain;
};

// Step 2: the noise-free transducer voltages of the model's stress and strain at the n sample
// times k dt.
VoltageTraces ideal_voltages(const ProtocolModel& model, std::size_t n, double dt,
                             double volts_per_Pa, double volts_per_strain) {
  VoltageTraces v{.torque = std::vector<double>(n), .strain = std::vector<double>(n)};
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    v.torque[k] = model.stress(t) * volts_per_Pa;
    v.strain[k] = model.strain(t) * volts_per_strain;
  }
  return v;
}

// Step 3, the transducer lag (time constant tau_t > 0): the exact response of y' = (x - y)/tau to
// an input linear between samples, y_{k+1} = x_{k+1} - s tau + (y_k - x_k + s tau) a, with s the
// input slope and a = e^{-dt/tau}; the transducer starts settled (at rest).
void apply_transducer_lag(std::vector<double>& torque, double dt, double tau_t) {
  const double a = std::exp(-dt / tau_t);
  double x_prev = torque[0];
  double y = torque[0];
  for (std::size_t k = 1; k < torque.size(); ++k) {
    const double x = torque[k];
    const double s_tau = (x - x_prev) / dt * tau_t;
    y = x - s_tau + (y - x_prev + s_tau) * a;
    x_prev = x;
    torque[k] = y;
  }
}

// Step 4: hum, noise, offsets, drift, then the ADC (quantisation and clipping, both recorded in
// the truth, with a warning for clipped samples).
void add_disturbances_and_digitise(const SyntheticReversalOptions& o, double dt,
                                   double volts_per_Pa, VoltageTraces& v, SyntheticTruth& truth) {
  NormalSource normal(o.seed);
  Ar1Noise torque_noise(o.torque_noise_V, o.noise_ar1);
  Ar1Noise strain_noise(o.strain_noise_V, o.noise_ar1);
  const bool noisy = o.torque_noise_V > 0.0 || o.strain_noise_V > 0.0;
  const double lsb = 2.0 * o.adc_range_V / std::ldexp(1.0, o.adc_bits);
  const double code_min = -std::ldexp(1.0, o.adc_bits - 1);
  const double code_max = std::ldexp(1.0, o.adc_bits - 1) - 1.0;
  std::size_t clipped = 0;
  auto adc = [&](double volts) {
    if (!o.quantise) return volts;
    double code = std::nearbyint(volts / lsb);
    if (code < code_min || code > code_max) {
      ++clipped;
      code = std::clamp(code, code_min, code_max);
    }
    return code * lsb;
  };
  const double omega = 2.0 * std::numbers::pi * o.mains_frequency_hz;
  std::vector<double>& torque = v.torque;
  std::vector<double>& strain = v.strain;
  for (std::size_t k = 0; k < torque.size(); ++k) {
    const double t = static_cast<double>(k) * dt;
    double vt = torque[k] + o.torque_offset_V + o.torque_drift_V_per_s * t;
    double vs = strain[k] + o.strain_offset_V;
    if (o.mains_hum_V > 0.0) vt += o.mains_hum_V * std::sin(omega * t + o.mains_phase_rad);
    if (noisy) {
      // Both deviates are always drawn, so each channel's noise does not depend on whether the
      // other channel is noisy.
      const double wt = normal.next();
      const double ws = normal.next();
      vt += torque_noise.next(wt);
      vs += strain_noise.next(ws);
    }
    torque[k] = adc(vt);
    strain[k] = adc(vs);
  }
  truth.clipped_samples = clipped;
  if (o.quantise) {
    truth.torque_lsb_V = lsb;
    truth.stress_lsb_Pa = lsb / volts_per_Pa;
  }
  if (clipped > 0) {
    truth.warnings.push_back(
        fmt::format("{} samples clipped at the ADC range of +-{} V", clipped, o.adc_range_V));
  }
}

// Step 5: the block of the two voltage channels (uniform time base from 0 at dt) with the
// generator's options as properties.
Block trace_block(const SyntheticReversalOptions& o, const calibration::InstrumentProfile& profile,
                  const SyntheticTruth& truth, double dt, VoltageTraces&& v) {
  Block block;
  block.name = "synthetic_reversal";
  Properties& p = block.properties;
  p.set("sample_rate_hz", number(o.sample_rate_hz));
  p.set("temperature_C", number(o.temperature_C));
  p.set("generator", "shearrev synth reversal");
  p.set("synth_seed", fmt::format("{}", o.seed));
  p.set("synth_profile", profile.source_path.empty() ? profile.name : profile.source_path);
  p.set("synth_shear_rate_1_per_s", number(o.shear_rate_1_per_s));
  p.set("synth_strain_amplitude", number(o.strain_amplitude));
  p.set("synth_legs", fmt::format("{}", o.legs));
  p.set("synth_eta0_Pa_s", number(o.eta0_Pa_s));
  p.set("synth_eta_H", number(o.eta_H));
  p.set("synth_eta_C", number(o.eta_C));
  p.set("synth_recovery_delay_strain", number(o.recovery_delay_strain));
  p.set("synth_recovery_strain", number(o.recovery_strain));
  p.set("synth_motor_response", motor_response_name(o.motor_response));
  p.set("synth_motor_lag_s", number(o.motor_lag_s));
  p.set("synth_torque_time_constant_s", number(truth.torque_time_constant_s));
  p.set("synth_torque_noise_V", number(o.torque_noise_V));
  p.set("synth_strain_noise_V", number(o.strain_noise_V));
  p.set("synth_noise_ar1", number(o.noise_ar1));
  p.set("synth_mains_hum_V", number(o.mains_hum_V));
  p.set("synth_torque_drift_V_per_s", number(o.torque_drift_V_per_s));
  p.set("synth_adc",
        o.quantise ? fmt::format("{} bit, +-{} V", o.adc_bits, o.adc_range_V) : std::string("off"));

  auto voltage_channel = [&](const std::string& name, std::vector<double>&& samples) {
    Channel c = make_channel(name, std::move(samples), "V");
    c.time_base = TimeBase{0.0, dt};
    return c;
  };
  block.channels.push_back(voltage_channel(profile.torque.column, std::move(v.torque)));
  block.channels.push_back(voltage_channel(profile.strain.column, std::move(v.strain)));
  return block;
}

}  // namespace

Expected<SyntheticTrace> synthesize_reversal(const SyntheticReversalOptions& o,
                                             const calibration::InstrumentProfile& profile) {
  SHEARREV_RETURN_IF_ERROR(o.validate());
  SHEARREV_RETURN_IF_ERROR(check_profile(profile));
  const ProtocolModel model(o);
  SHEARREV_ASSIGN_OR_RETURN(SyntheticTruth truth, protocol_truth(o, profile, model));

  const double dt = 1.0 / o.sample_rate_hz;
  const double duration = model.stop_time() + o.rest_after_s;
  const auto n = static_cast<std::size_t>(std::floor(duration / dt + 1e-9)) + 1;
  truth.samples = n;
  const double volts_per_Pa =
      1.0 / (truth.stress_per_torque_Pa_per_N_m * profile.torque.gain_N_m_per_V);
  const double volts_per_strain =
      1.0 / (truth.strain_per_angle_1_per_rad * profile.strain.gain_rad_per_V);
  truth.stress_noise_Pa = o.torque_noise_V / volts_per_Pa;
  truth.strain_noise = o.strain_noise_V / volts_per_strain;

  VoltageTraces volts = ideal_voltages(model, n, dt, volts_per_Pa, volts_per_strain);
  if (truth.torque_time_constant_s > 0.0) {
    apply_transducer_lag(volts.torque, dt, truth.torque_time_constant_s);
  }
  add_disturbances_and_digitise(o, dt, volts_per_Pa, volts, truth);

  SyntheticTrace out;
  out.dataset.format = "synthetic";
  out.dataset.blocks.push_back(trace_block(o, profile, truth, dt, std::move(volts)));
  out.truth = std::move(truth);
  return out;
}

}  // namespace shearrev::reversal
