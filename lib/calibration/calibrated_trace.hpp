#pragma once
/// The output of calibration and the input of the reversal analysis: time, shear stress and
/// strain as SI samples, plus what calibration did to get them.
#include <cstddef>
#include <string>
#include <vector>

namespace shearrev::calibration {

struct CalibratedTrace {
  std::vector<double> time_s;     ///< sample times [s], strictly increasing
  std::vector<double> stress_Pa;  ///< shear stress [Pa], offset (and drift) removed
  std::vector<double> strain;     ///< strain [-], zero at the quiescent baseline before motion

  std::size_t motion_start_index = 0;   ///< first sample of motion (end of the rest baseline)
  std::size_t motion_end_index = 0;     ///< one past the last moving sample (== size if none)
  bool has_baseline_before = false;     ///< a quiescent baseline before motion was found
  bool has_baseline_after = false;      ///< and one after motion stopped
  double torque_offset_V = 0.0;         ///< offset used [V] (or stress offset [Pa], direct)
  double strain_offset_V = 0.0;         ///< offset used [V] (or strain offset, direct)
  bool drift_removed = false;           ///< linear torque drift between baselines removed
  double drift_Pa_per_s = 0.0;          ///< removed drift rate [Pa/s]
  double torque_time_constant_s = 0.0;  ///< from the profile; the read-off masks 5 of them
  double stress_resolution_Pa = 0.0;    ///< smallest non-zero step seen in the stress samples
  std::vector<std::string> warnings;
};

}  // namespace shearrev::calibration
