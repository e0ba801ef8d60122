#pragma once
// In-memory calibrated traces of a triangle-strain reversal test with an exactly known
// two-component response (docs/physics.md §7.6):
//   eta_rev(gamma) = eta_H + eta_C (1 - exp(-max(0, gamma - gamma_d) / gamma_c)),
// stress sigma(t) = eta0 (eta_H v(t) + s(t) eta_C |rate| g(gamma(t))), with v the actual strain
// rate, s its sign and gamma the strain since v last changed sign. Optional artefacts: a linear
// motor velocity ramp centred on each reversal, a first-order transducer lag, AR(1) stress noise,
// white strain noise, a constant stress offset; a second rate from some leg on, a shortened last
// leg (a stopped run) and arbitrary sample times (e.g. log-spaced after each reversal, as the
// simulator writes them).
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "calibration/calibrated_trace.hpp"

namespace shearrev::reversal::testing {

struct TraceSpec {
  double dt_s = 5e-4;          // sample interval [s]
  double rest_before_s = 0.5;  // [s]
  double rest_after_s = 0.5;   // [s]
  double rate = 1.0;           // nominal |rate| [1/s]
  double amplitude = 10.0;     // strain per leg
  int legs = 5;
  double first_sign = +1.0;  // direction of the first leg
  double ramp_s = 0.0;       // motor velocity ramp at each reversal [s]
  double eta0 = 1.0;         // [Pa s]
  double eta_H = 10.0;
  double eta_C = 20.0;
  double gamma_d = 0.2;
  double gamma_c = 0.7;
  double tau_s = 0.0;  // transducer lag applied to the stress [s]
  double stress_noise_Pa = 0.5;
  double noise_correlation = 0.0;  // AR(1) coefficient per sample, [0, 1)
  double strain_noise = 1e-5;
  double stress_offset_Pa = 0.0;
  unsigned seed = 1;
  double second_rate = 0.0;  // when > 0: the rate of legs rate_change_leg and later [1/s]
  int rate_change_leg = 0;
  double last_leg_fraction = 1.0;  // the last leg covers this fraction of the amplitude
  std::vector<double> times;       // sample times [s]; empty: uniform dt_s from 0
};

struct BuiltTrace {
  calibration::CalibratedTrace trace;
  std::vector<double> reversal_times;
};

inline BuiltTrace build_trace(const TraceSpec& s) {
  BuiltTrace out;
  const auto leg_rate = [&s](int k) {
    return s.second_rate > 0.0 && k >= s.rate_change_leg ? s.second_rate : s.rate;
  };
  const auto leg_amplitude = [&s](int k) {
    return k == s.legs - 1 ? s.last_leg_fraction * s.amplitude : s.amplitude;
  };
  const double t0 = s.rest_before_s;
  std::vector<double> leg_start(static_cast<std::size_t>(s.legs) + 1, t0);
  for (int k = 0; k < s.legs; ++k) {
    leg_start[k + 1] = leg_start[k] + leg_amplitude(k) / leg_rate(k);
  }
  const double t_end = leg_start.back();
  for (int k = 1; k < s.legs; ++k) out.reversal_times.push_back(leg_start[k]);
  std::mt19937_64 rng(s.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<double> times = s.times;
  if (times.empty()) {
    const auto n = static_cast<std::size_t>((t_end + s.rest_after_s) / s.dt_s);
    times.resize(n);
    for (std::size_t i = 0; i < n; ++i) times[i] = static_cast<double>(i) * s.dt_s;
  }
  const std::size_t n = times.size();
  auto& tr = out.trace;
  tr.time_s = times;
  tr.stress_Pa.resize(n);
  tr.strain.resize(n);
  tr.torque_time_constant_s = s.tau_s;
  const double T = s.ramp_s;
  double filtered = 0.0, noise = 0.0;
  const double rho = s.noise_correlation;
  // Corner values of the sharp triangle at each leg start.
  std::vector<double> corner(static_cast<std::size_t>(s.legs) + 1, 0.0);
  for (int k = 0; k < s.legs; ++k) {
    corner[k + 1] = corner[k] + ((k % 2 == 0) ? 1.0 : -1.0) * leg_amplitude(k);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double t = times[i];
    double x = 0.0, v = 0.0, gamma = 0.0, direction = 0.0, rate = s.rate;
    if (t > t0 && t < t_end) {
      const int k =
          std::min(static_cast<int>(std::upper_bound(leg_start.begin(), leg_start.end(), t) -
                                    leg_start.begin()) -
                       1,
                   s.legs - 1);
      rate = leg_rate(k);
      const double w = t - leg_start[k];
      direction = (k % 2 == 0) ? 1.0 : -1.0;
      x = corner[k] + direction * rate * w;
      v = direction * rate;
      // Strain since the motor velocity last changed sign, i.e. from the rounded apex, which
      // lies rate*T/4 short of the sharp corner.
      gamma = (k == 0) ? rate * w : rate * w - rate * T / 4.0;
      // Within T/2 of a reversal the velocity ramps linearly through zero and the path is the
      // parabola apex - before (rate T/4 + rate d^2 / T) (ramps need equal rates on both sides).
      for (std::size_t r = 0; r < out.reversal_times.size(); ++r) {
        const double d = t - out.reversal_times[r];
        if (T > 0.0 && std::abs(d) < 0.5 * T) {
          const double before = (r % 2 == 0) ? 1.0 : -1.0;  // direction of the leg before
          x = corner[r + 1] - before * (rate * T / 4.0 + rate * d * d / T);
          v = -before * rate * 2.0 * d / T;
          direction = d < 0.0 ? before : -before;
          // Before the velocity zero the structure is that of the steady leg before.
          gamma = d < 0.0 ? s.amplitude : rate * d * d / T;
        }
      }
    } else if (t >= t_end) {
      x = corner.back();
    }
    const double g = 1.0 - std::exp(-std::max(0.0, gamma - s.gamma_d) / s.gamma_c);
    const double sigma = s.eta0 * (s.eta_H * v + direction * s.eta_C * rate * g);
    const double step = i > 0 ? t - times[i - 1] : 0.0;
    const double lag = s.tau_s > 0.0 ? 1.0 - std::exp(-step / s.tau_s) : 1.0;
    filtered += lag * (sigma - filtered);
    noise = rho * noise + std::sqrt(1.0 - rho * rho) * s.stress_noise_Pa * gauss(rng);
    tr.stress_Pa[i] = s.first_sign * filtered + noise + s.stress_offset_Pa;
    tr.strain[i] = s.first_sign * x + s.strain_noise * gauss(rng);
  }
  const auto index_of = [&](double time) {
    return static_cast<std::size_t>(std::lower_bound(times.begin(), times.end(), time) -
                                    times.begin());
  };
  tr.motion_start_index = index_of(t0);
  tr.motion_end_index = index_of(t_end);
  tr.has_baseline_before = s.rest_before_s > 0.0;
  tr.has_baseline_after = s.rest_after_s > 0.0;
  return out;
}

// Mean of the model eta_rev over [lo, hi] (uniform in strain), by the trapezoid rule: the exact
// expectation of the read-off's hydrodynamic window for a trace without artefacts.
inline double model_window_mean(const TraceSpec& s, double lo, double hi) {
  const int m = 20000;
  double sum = 0.0;
  for (int i = 0; i <= m; ++i) {
    const double gamma = lo + (hi - lo) * i / m;
    const double g = 1.0 - std::exp(-std::max(0.0, gamma - s.gamma_d) / s.gamma_c);
    sum += (i == 0 || i == m ? 0.5 : 1.0) * (s.eta_H + s.eta_C * g);
  }
  return sum / m;
}

}  // namespace shearrev::reversal::testing
