#include "calibration/profile.hpp"

#include <cctype>
#include <cmath>

namespace shearrev::calibration {

const char* geometry_kind_name(GeometryKind kind) {
  return kind == GeometryKind::kConePlate ? "cone_plate" : "parallel_plate";
}

bool is_iso_date(std::string_view text) {
  if (text.size() != 10 || text[4] != '-' || text[7] != '-') return false;
  for (std::size_t i : {0, 1, 2, 3, 5, 6, 8, 9}) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return false;
  }
  auto number = [&](std::size_t from, std::size_t len) {
    int v = 0;
    for (std::size_t i = from; i < from + len; ++i) v = v * 10 + (text[i] - '0');
    return v;
  };
  const int year = number(0, 4);
  const int month = number(5, 2);
  const int day = number(8, 2);
  if (month < 1 || month > 12 || day < 1) return false;
  static constexpr int kDays[12] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (day > kDays[month - 1]) return false;
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  return !(month == 2 && day == 29 && !leap);
}

namespace {
Status check_offset(const Offset& offset, const char* key, const char* unit) {
  if (!offset.automatic && !std::isfinite(offset.volts)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{} = {}; expected a finite number [{}] or \"auto\"", key, offset.volts,
                      unit);
  }
  return Status::ok();
}
Status check_gain(double gain, const char* key, const char* unit) {
  if (!(gain > 0.0) || !std::isfinite(gain)) {
    return make_error(ErrorCode::kInvalidArgument, "{} = {}; expected a positive number [{}]", key,
                      gain, unit);
  }
  return Status::ok();
}
Status check_column(const std::string& column, const char* key) {
  if (column.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "{} is empty; expected a channel name", key);
  }
  return Status::ok();
}
}  // namespace

Status InstrumentProfile::validate() const {
  if (name.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "instrument.name is empty; expected a name");
  }
  if (!is_iso_date(valid_from)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "instrument.valid_from = \"{}\"; expected a date yyyy-mm-dd", valid_from);
  }
  if (version < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "instrument.version = {}; expected an integer >= 1", version);
  }
  if (direct) {
    if (has_geometry) SHEARREV_RETURN_IF_ERROR(geometry.validate());
    SHEARREV_RETURN_IF_ERROR(check_column(direct_channels.stress_column, "channels.stress.column"));
    SHEARREV_RETURN_IF_ERROR(check_column(direct_channels.strain_column, "channels.strain.column"));
    if (direct_channels.stress_offset_given) {
      SHEARREV_RETURN_IF_ERROR(
          check_offset(direct_channels.stress_offset, "channels.stress.offset_Pa", "Pa"));
    }
    if (!(direct_channels.time_constant_s >= 0.0) ||
        !std::isfinite(direct_channels.time_constant_s)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "channels.stress.time_constant_s = {}; expected a number >= 0 [s]",
                        direct_channels.time_constant_s);
    }
  } else {
    SHEARREV_RETURN_IF_ERROR(geometry.validate());
    SHEARREV_RETURN_IF_ERROR(check_column(torque.column, "channels.torque.column"));
    SHEARREV_RETURN_IF_ERROR(
        check_gain(torque.gain_N_m_per_V, "channels.torque.gain_N_m_per_V", "N m per V"));
    SHEARREV_RETURN_IF_ERROR(check_offset(torque.offset, "channels.torque.offset_V", "V"));
    if (!(torque.time_constant_s >= 0.0) || !std::isfinite(torque.time_constant_s)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "channels.torque.time_constant_s = {}; expected a number >= 0 [s]",
                        torque.time_constant_s);
    }
    SHEARREV_RETURN_IF_ERROR(check_column(strain.column, "channels.strain.column"));
    SHEARREV_RETURN_IF_ERROR(
        check_gain(strain.gain_rad_per_V, "channels.strain.gain_rad_per_V", "rad per V"));
    SHEARREV_RETURN_IF_ERROR(check_offset(strain.offset, "channels.strain.offset_V", "V"));
  }
  if (solvent) SHEARREV_RETURN_IF_ERROR(solvent->validate());
  return Status::ok();
}

}  // namespace shearrev::calibration
