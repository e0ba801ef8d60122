#pragma once
/// The output of calibration and the input of the reversal analysis: time, shear stress and
/// strain as SI samples, plus what calibration did to get them.
#include <cstddef>
#include <string>
#include <vector>

#include "core/time_axis.hpp"

namespace shearrev::calibration {

struct CalibratedTrace {
  /// Sample times [s], strictly increasing: stored, or the file's uniform time base (a DAQ
  /// clock) computed on access, so a 10^7-sample trace does not carry 80 MB of times.
  SampleTimes time_s;
  std::vector<double> stress_Pa;  ///< shear stress [Pa], offset (and drift) removed
  std::vector<double> strain;     ///< strain [-], zero at the quiescent baseline before motion

  std::size_t motion_start_index = 0;    ///< first sample of motion (end of the rest baseline)
  std::size_t motion_end_index = 0;      ///< one past the last moving sample (== size if none)
  bool has_baseline_before = false;      ///< a quiescent baseline before motion was found
  bool has_baseline_after = false;       ///< and one after motion stopped
  std::size_t baseline_before_end = 0;   ///< baseline before motion = samples [0, this)
  std::size_t baseline_after_begin = 0;  ///< baseline after motion = samples [this, size)
  double motion_start_time_s = 0.0;      ///< start instant (rest line meets first leg) [s]
  double motion_end_time_s = 0.0;        ///< stop instant [s]
  double torque_offset_V = 0.0;          ///< offset used [V] (or stress offset [Pa], direct)
  double strain_offset_V = 0.0;          ///< offset used [V] (or strain offset, direct)
  bool drift_removed = false;            ///< linear torque drift between baselines removed
  double drift_Pa_per_s = 0.0;           ///< removed drift rate [Pa/s]
  double torque_time_constant_s = 0.0;   ///< from the profile; the read-off corrects the lag
  /// false when the profile did not state time_constant_s at all (then the read-off warns that
  /// no lag correction or mask is applied); true when it was given, 0 included.
  bool torque_time_constant_known = true;
  double stress_resolution_Pa = 0.0;  ///< smallest non-zero step seen in the stress samples
                                      ///< (the ADC quantisation step, robust estimate) [Pa]
  /// The strain's smallest non-zero step (ADC quantisation, robust estimate) [-]; 0 when none.
  double strain_resolution = 0.0;
  double stress_per_volt_Pa = 0.0;    ///< gain * stress_per_torque [Pa / V] (1 in direct form)
  double strain_per_volt = 0.0;       ///< gain * strain_per_angle [1 / V] (1 in direct form)
  std::vector<std::string> warnings;  ///< one line each, naming the file
};

}  // namespace shearrev::calibration
