#include <cmath>
#include <numbers>

#include "calibration/profile.hpp"

namespace shearrev::calibration {

double Geometry::stress_per_torque() const {
  const double r3 = radius_m * radius_m * radius_m;
  if (kind == GeometryKind::kConePlate) return 3.0 / (2.0 * std::numbers::pi * r3);
  return 2.0 / (std::numbers::pi * r3);
}

double Geometry::strain_per_angle() const {
  if (kind == GeometryKind::kConePlate) return 1.0 / cone_angle_rad;
  return radius_m / gap_m;
}

Status Geometry::validate() const {
  if (!(radius_m > 0.0) || !std::isfinite(radius_m)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "geometry.radius_m = {}; expected a positive length in metres", radius_m);
  }
  if (kind == GeometryKind::kConePlate) {
    if (!(cone_angle_rad > 0.0 && cone_angle_rad < 0.3)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "geometry.cone_angle_rad = {}; expected 0 < angle < 0.3 rad",
                        cone_angle_rad);
    }
  } else if (!(gap_m > 0.0) || !std::isfinite(gap_m)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "geometry.gap_m = {}; expected a positive gap in metres for parallel plates",
                      gap_m);
  }
  return Status::ok();
}

}  // namespace shearrev::calibration
