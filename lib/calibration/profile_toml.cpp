#include "calibration/profile_toml.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <exception>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "calibration/solvent.hpp"
#include "core/atomic_file.hpp"

namespace shearrev::calibration {
namespace {

// A TOML basic string with escapes (also keeps error messages on one line).
std::string toml_string(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"') {
      out += "\\\"";
    } else if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      out += fmt::format("\\u{:04X}", static_cast<unsigned>(u));
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// The value of a node as the user wrote it (roughly), for error messages.
std::string show(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: {
      std::string_view text = node.as_string()->get();
      const bool cut = text.size() > 60;
      std::size_t keep = 60;
      while (cut && keep > 0 && (static_cast<unsigned char>(text[keep]) & 0xC0) == 0x80) --keep;
      if (cut) text = text.substr(0, keep);  // whole UTF-8 characters only
      return fmt::format("{}{} (a string)", toml_string(text), cut ? "..." : "");
    }
    case toml::node_type::integer:
      return fmt::format("{} (an integer)", node.as_integer()->get());
    case toml::node_type::floating_point:
      return fmt::format("{} (a number)", node.as_floating_point()->get());
    case toml::node_type::boolean:
      return fmt::format("{} (a boolean)", node.as_boolean()->get());
    case toml::node_type::date: {
      const toml::date d = node.as_date()->get();
      return fmt::format("{:04}-{:02}-{:02} (a date)", d.year, d.month, d.day);
    }
    case toml::node_type::time:
      return "a time of day";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "an empty value";
  }
}

// Reads one profile, keeping the file name for every message.
class Reader {
 public:
  explicit Reader(std::string_view file) : file_(file) {}

  // "file:line:column" when toml++ knows where the node is, else "file".
  [[nodiscard]] std::string where(const toml::node& node) const { return where(node.source()); }
  [[nodiscard]] std::string where(const toml::source_region& region) const {
    if (region.begin.line == 0) return file_;
    return fmt::format("{}:{}:{}", file_, region.begin.line, region.begin.column);
  }

  [[nodiscard]] Error missing(const toml::table& table, std::string_view path, std::string_view key,
                              std::string_view expected) const {
    const std::string table_name = path.empty() ? "the top level" : fmt::format("[{}]", path);
    return make_error(ErrorCode::kInvalidArgument, "{}: missing key '{}' in {}; expected {}",
                      where(table), join(path, key), table_name, expected);
  }

  [[nodiscard]] Error wrong(const toml::node& node, std::string_view path, std::string_view key,
                            std::string_view expected) const {
    return make_error(ErrorCode::kInvalidArgument, "{}: {} = {}; expected {}", where(node),
                      join(path, key), show(node), expected);
  }

  static std::string join(std::string_view path, std::string_view key) {
    return path.empty() ? std::string(key) : fmt::format("{}.{}", path, key);
  }

  // Every key of `table` must be in `allowed`.
  [[nodiscard]] Status only_keys(const toml::table& table, std::string_view path,
                                 std::initializer_list<std::string_view> allowed,
                                 std::string_view hint = {}) const {
    for (auto&& [key, node] : table) {
      bool known = false;
      for (std::string_view a : allowed) known = known || key.str() == a;
      if (known) continue;
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      // The key's own position when toml++ recorded it, else its value's.
      const bool key_known = key.source().begin.line != 0;
      return make_error(ErrorCode::kInvalidArgument, "{}: unknown key '{}'{}; expected one of: {}",
                        key_known ? where(key.source()) : where(node), join(path, key.str()), hint,
                        list);
    }
    return Status::ok();
  }

  [[nodiscard]] Expected<const toml::table*> table(const toml::table& parent, std::string_view path,
                                                   std::string_view key, bool required) const {
    const toml::node* node = parent.get(key);
    if (node == nullptr) {
      if (required) return missing(parent, path, key, "a table");
      return static_cast<const toml::table*>(nullptr);
    }
    if (!node->is_table()) return wrong(*node, path, key, "a table");
    return node->as_table();
  }

  [[nodiscard]] Expected<std::string> string(const toml::table& t, std::string_view path,
                                             std::string_view key, bool required,
                                             std::string fallback = {}) const {
    const toml::node* node = t.get(key);
    if (node == nullptr) {
      if (required) return missing(t, path, key, "a string");
      return fallback;
    }
    if (!node->is_string()) return wrong(*node, path, key, "a string");
    std::string value = node->as_string()->get();
    if (required && value.empty()) return wrong(*node, path, key, "a non-empty string");
    return value;
  }

  // A finite number (integer or float) satisfying `rule`, described by `expected`.
  template <typename Rule>
  [[nodiscard]] Expected<double> number(const toml::table& t, std::string_view path,
                                        std::string_view key, std::string_view expected, Rule rule,
                                        std::optional<double> fallback = std::nullopt) const {
    const toml::node* node = t.get(key);
    if (node == nullptr) {
      if (!fallback) return missing(t, path, key, expected);
      return *fallback;
    }
    if (!node->is_number()) return wrong(*node, path, key, expected);
    const double value = node->value<double>().value_or(std::nan(""));
    if (!std::isfinite(value) || !rule(value)) return wrong(*node, path, key, expected);
    return value;
  }

  // A number or the string "auto"; absent = "auto".
  [[nodiscard]] Expected<Offset> offset(const toml::table& t, std::string_view path,
                                        std::string_view key, std::string_view unit) const {
    const toml::node* node = t.get(key);
    if (node == nullptr) return Offset{.automatic = true, .volts = 0.0};
    const std::string expected = fmt::format("a number [{}] or \"auto\"", unit);
    if (node->is_string()) {
      if (node->as_string()->get() == "auto") return Offset{.automatic = true, .volts = 0.0};
      return wrong(*node, path, key, expected);
    }
    if (!node->is_number()) return wrong(*node, path, key, expected);
    const double value = node->value<double>().value_or(std::nan(""));
    if (!std::isfinite(value)) return wrong(*node, path, key, expected);
    return Offset{.automatic = false, .volts = value};
  }

 private:
  std::string file_;
};

bool positive(double v) { return v > 0.0; }
bool non_negative(double v) { return v >= 0.0; }
bool any(double) { return true; }

Status parse_instrument(const Reader& r, const toml::table& t, InstrumentProfile& p) {
  constexpr std::string_view kPath = "instrument";
  SHEARREV_RETURN_IF_ERROR(
      r.only_keys(t, kPath, {"name", "valid_from", "version", "derived_from", "description"}));
  SHEARREV_ASSIGN_OR_RETURN(p.name, r.string(t, kPath, "name", true));
  const toml::node* date = t.get("valid_from");
  constexpr std::string_view kDate = "a date yyyy-mm-dd (TOML date or string)";
  if (date == nullptr) return r.missing(t, kPath, "valid_from", kDate);
  if (date->is_date()) {
    const toml::date d = date->as_date()->get();
    p.valid_from = fmt::format("{:04}-{:02}-{:02}", d.year, d.month, d.day);
  } else if (date->is_string()) {
    p.valid_from = date->as_string()->get();
  } else {
    return r.wrong(*date, kPath, "valid_from", kDate);
  }
  if (!is_iso_date(p.valid_from)) return r.wrong(*date, kPath, "valid_from", kDate);
  if (const toml::node* v = t.get("version")) {
    if (!v->is_integer() || v->as_integer()->get() < 1 ||
        v->as_integer()->get() > std::numeric_limits<int>::max()) {
      return r.wrong(*v, kPath, "version", "an integer >= 1");
    }
    p.version = static_cast<int>(v->as_integer()->get());
  }
  SHEARREV_ASSIGN_OR_RETURN(p.derived_from, r.string(t, kPath, "derived_from", false));
  SHEARREV_ASSIGN_OR_RETURN(p.description, r.string(t, kPath, "description", false));
  return Status::ok();
}

Status parse_geometry(const Reader& r, const toml::table& t, Geometry& g) {
  constexpr std::string_view kPath = "geometry";
  const toml::node* kind = t.get("kind");
  constexpr std::string_view kKinds = "\"cone_plate\" or \"parallel_plate\"";
  if (kind == nullptr) return r.missing(t, kPath, "kind", kKinds);
  if (!kind->is_string()) return r.wrong(*kind, kPath, "kind", kKinds);
  const std::string& name = kind->as_string()->get();
  if (name == "cone_plate") {
    g.kind = GeometryKind::kConePlate;
    SHEARREV_RETURN_IF_ERROR(r.only_keys(t, kPath, {"kind", "radius_m", "cone_angle_rad"},
                                         " (gap_m is for parallel_plate)"));
    SHEARREV_ASSIGN_OR_RETURN(
        g.cone_angle_rad, r.number(t, kPath, "cone_angle_rad", "a cone angle 0 < alpha < 0.3 [rad]",
                                   [](double v) { return v > 0.0 && v < 0.3; }));
  } else if (name == "parallel_plate") {
    g.kind = GeometryKind::kParallelPlate;
    SHEARREV_RETURN_IF_ERROR(r.only_keys(t, kPath, {"kind", "radius_m", "gap_m"},
                                         " (cone_angle_rad is for cone_plate)"));
    SHEARREV_ASSIGN_OR_RETURN(g.gap_m, r.number(t, kPath, "gap_m", "a positive gap [m]", positive));
  } else {
    return r.wrong(*kind, kPath, "kind", kKinds);
  }
  SHEARREV_ASSIGN_OR_RETURN(g.radius_m,
                            r.number(t, kPath, "radius_m", "a positive radius [m]", positive));
  return Status::ok();
}

Status parse_channels(const Reader& r, const toml::table& channels, InstrumentProfile& p) {
  constexpr std::string_view kPath = "channels";
  SHEARREV_RETURN_IF_ERROR(r.only_keys(channels, kPath, {"torque", "strain", "stress", "time"}));
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* torque, r.table(channels, kPath, "torque", false));
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* stress, r.table(channels, kPath, "stress", false));
  if (torque != nullptr && stress != nullptr) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: channels has both [channels.torque] (voltage form) and "
                      "[channels.stress] (direct form); expected one of them",
                      r.where(*stress));
  }
  if (torque == nullptr && stress == nullptr) {
    return r.missing(channels, kPath, "torque",
                     "a table [channels.torque] (or [channels.stress] for the direct form)");
  }
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* strain, r.table(channels, kPath, "strain", true));
  p.direct = stress != nullptr;
  if (p.direct) {
    constexpr std::string_view kStress = "channels.stress";
    constexpr std::string_view kStrain = "channels.strain";
    SHEARREV_RETURN_IF_ERROR(r.only_keys(*stress, kStress,
                                         {"column", "offset_Pa", "time_constant_s"},
                                         " (the direct form has no gains)"));
    SHEARREV_RETURN_IF_ERROR(
        r.only_keys(*strain, kStrain, {"column"}, " (the direct form has no gains or offsets)"));
    SHEARREV_ASSIGN_OR_RETURN(p.direct_channels.stress_column,
                              r.string(*stress, kStress, "column", true));
    SHEARREV_ASSIGN_OR_RETURN(p.direct_channels.strain_column,
                              r.string(*strain, kStrain, "column", true));
    p.direct_channels.stress_offset_given = stress->get("offset_Pa") != nullptr;
    p.direct_channels.time_constant_given = stress->get("time_constant_s") != nullptr;
    SHEARREV_ASSIGN_OR_RETURN(p.direct_channels.time_constant_s,
                              r.number(*stress, kStress, "time_constant_s",
                                       "a time constant >= 0 [s]", non_negative, 0.0));
    if (p.direct_channels.stress_offset_given) {
      SHEARREV_ASSIGN_OR_RETURN(p.direct_channels.stress_offset,
                                r.offset(*stress, kStress, "offset_Pa", "Pa"));
    }
  } else {
    constexpr std::string_view kTorque = "channels.torque";
    constexpr std::string_view kStrain = "channels.strain";
    SHEARREV_RETURN_IF_ERROR(
        r.only_keys(*torque, kTorque, {"column", "gain_N_m_per_V", "offset_V", "time_constant_s"}));
    SHEARREV_RETURN_IF_ERROR(
        r.only_keys(*strain, kStrain, {"column", "gain_rad_per_V", "offset_V"}));
    SHEARREV_ASSIGN_OR_RETURN(p.torque.column, r.string(*torque, kTorque, "column", true));
    SHEARREV_ASSIGN_OR_RETURN(
        p.torque.gain_N_m_per_V,
        r.number(*torque, kTorque, "gain_N_m_per_V", "a positive gain [N m per V]", positive));
    SHEARREV_ASSIGN_OR_RETURN(p.torque.offset, r.offset(*torque, kTorque, "offset_V", "V"));
    p.torque.time_constant_given = torque->get("time_constant_s") != nullptr;
    SHEARREV_ASSIGN_OR_RETURN(p.torque.time_constant_s,
                              r.number(*torque, kTorque, "time_constant_s",
                                       "a time constant >= 0 [s]", non_negative, 0.0));
    SHEARREV_ASSIGN_OR_RETURN(p.strain.column, r.string(*strain, kStrain, "column", true));
    SHEARREV_ASSIGN_OR_RETURN(
        p.strain.gain_rad_per_V,
        r.number(*strain, kStrain, "gain_rad_per_V", "a positive gain [rad per V]", positive));
    SHEARREV_ASSIGN_OR_RETURN(p.strain.offset, r.offset(*strain, kStrain, "offset_V", "V"));
  }
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* time, r.table(channels, kPath, "time", false));
  if (time != nullptr) {
    SHEARREV_RETURN_IF_ERROR(r.only_keys(*time, "channels.time", {"column"}));
    SHEARREV_ASSIGN_OR_RETURN(p.time_column, r.string(*time, "channels.time", "column", true));
  }
  return Status::ok();
}

Status parse_solvent(const Reader& r, const toml::table& t, SolventSpec& s) {
  constexpr std::string_view kPath = "solvent";
  constexpr std::string_view kModels = "\"constant\", \"arrhenius\", \"vft\" or \"cheng\"";
  const toml::node* model = t.get("model");
  if (model == nullptr) return r.missing(t, kPath, "model", kModels);
  if (!model->is_string()) return r.wrong(*model, kPath, "model", kModels);
  s.model = model->as_string()->get();
  constexpr std::string_view kViscosity = "a positive viscosity [Pa s]";
  if (s.model == "constant") {
    SHEARREV_RETURN_IF_ERROR(r.only_keys(t, kPath, {"model", "eta0_Pa_s"}));
    SHEARREV_ASSIGN_OR_RETURN(s.eta0_Pa_s, r.number(t, kPath, "eta0_Pa_s", kViscosity, positive));
  } else if (s.model == "arrhenius") {
    SHEARREV_RETURN_IF_ERROR(
        r.only_keys(t, kPath, {"model", "eta_ref_Pa_s", "T_ref_C", "Ea_over_R_K"}));
    SHEARREV_ASSIGN_OR_RETURN(s.eta_ref_Pa_s,
                              r.number(t, kPath, "eta_ref_Pa_s", kViscosity, positive));
    SHEARREV_ASSIGN_OR_RETURN(s.T_ref_C,
                              r.number(t, kPath, "T_ref_C", "a temperature above -273.15 [degC]",
                                       [](double v) { return v > -273.15; }));
    SHEARREV_ASSIGN_OR_RETURN(
        s.Ea_over_R_K, r.number(t, kPath, "Ea_over_R_K", "an activation temperature [K]", any));
  } else if (s.model == "vft") {
    SHEARREV_RETURN_IF_ERROR(r.only_keys(t, kPath, {"model", "A_Pa_s", "B_K", "T0_K"}));
    SHEARREV_ASSIGN_OR_RETURN(s.A_Pa_s, r.number(t, kPath, "A_Pa_s", kViscosity, positive));
    SHEARREV_ASSIGN_OR_RETURN(s.B_K, r.number(t, kPath, "B_K", "a number [K]", any));
    SHEARREV_ASSIGN_OR_RETURN(s.T0_K,
                              r.number(t, kPath, "T0_K", "a temperature >= 0 [K]", non_negative));
  } else if (s.model == "cheng") {
    SHEARREV_RETURN_IF_ERROR(r.only_keys(t, kPath, {"model", "glycerol_mass_fraction"}));
    SHEARREV_ASSIGN_OR_RETURN(
        s.glycerol_mass_fraction,
        r.number(t, kPath, "glycerol_mass_fraction", "a mass fraction in [0, 1]",
                 [](double v) { return v >= 0.0 && v <= 1.0; }));
  } else {
    return r.wrong(*model, kPath, "model", kModels);
  }
  return Status::ok();
}

Expected<InstrumentProfile> parse_table(const Reader& r, const toml::table& root,
                                        std::string_view file_name) {
  InstrumentProfile p;
  p.source_path = std::string(file_name);
  SHEARREV_RETURN_IF_ERROR(
      r.only_keys(root, "", {"instrument", "geometry", "channels", "solvent"}));
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* instrument, r.table(root, "", "instrument", true));
  SHEARREV_RETURN_IF_ERROR(parse_instrument(r, *instrument, p));
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* channels, r.table(root, "", "channels", true));
  SHEARREV_RETURN_IF_ERROR(parse_channels(r, *channels, p));
  // The direct form needs no geometry; when given it is still checked (and kept for reports).
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* geometry, r.table(root, "", "geometry", !p.direct));
  p.has_geometry = geometry != nullptr;
  if (geometry != nullptr) SHEARREV_RETURN_IF_ERROR(parse_geometry(r, *geometry, p.geometry));
  SHEARREV_ASSIGN_OR_RETURN(const toml::table* solvent, r.table(root, "", "solvent", false));
  if (solvent != nullptr) {
    SolventSpec spec;
    SHEARREV_RETURN_IF_ERROR(parse_solvent(r, *solvent, spec));
    p.solvent = spec;
  }
  // The per-key checks above already enforce every rule with a line number; this is a backstop
  // that keeps parse_profile and InstrumentProfile::validate from drifting apart.
  if (Status s = p.validate(); !s) return s.error().with_context(std::string(file_name));
  return p;
}

// --- writing ----------------------------------------------------------------------------------
// Written by hand rather than through toml++'s printer: toml++ 3.3 prints doubles with 17
// significant digits (0.0392 becomes 0.039199999999999999) and sorts keys, while a profile is
// read by people; fmt's "{}" is the shortest text that round-trips exactly.

std::string toml_number(double v) {
  std::string text = fmt::format("{}", v);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";  // keep it a TOML float
  return text;
}

std::string toml_offset(const Offset& offset) {
  return offset.automatic ? std::string("\"auto\"") : toml_number(offset.volts);
}

}  // namespace

Expected<InstrumentProfile> parse_profile(std::string_view toml_text, std::string_view file_name) {
  const Reader reader(file_name);
  try {
    const toml::table root = toml::parse(toml_text, std::string(file_name));
    return parse_table(reader, root, file_name);
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    std::string description(e.description());
    for (char& c : description) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    return make_error(ErrorCode::kParse, "{}:{}:{}: TOML syntax error: {}", file_name, begin.line,
                      begin.column, description);
  }
}

Expected<InstrumentProfile> load_profile(const std::filesystem::path& path) {
  auto bytes = read_file_bytes(path);
  if (!bytes) return bytes.error();
  return parse_profile(*bytes, path.string());
}

Expected<std::string> format_profile(const InstrumentProfile& p) {
  if (Status s = p.validate(); !s) return s.error().with_context("profile to write");
  std::string out;
  auto line = [&out](std::string_view key, const std::string& value) {
    out += fmt::format("{} = {}\n", key, value);
  };
  out += "# shearrev instrument profile (schema: lib/calibration/profile_toml.hpp)\n";
  out += "[instrument]\n";
  line("name", toml_string(p.name));
  out += fmt::format("valid_from = {}\n", p.valid_from);  // a TOML date, unquoted
  out += fmt::format("version = {}\n", p.version);
  if (!p.description.empty()) line("description", toml_string(p.description));
  if (!p.derived_from.empty()) line("derived_from", toml_string(p.derived_from));
  if (!p.direct || p.has_geometry) {
    out += "\n[geometry]\n";
    line("kind", toml_string(geometry_kind_name(p.geometry.kind)));
    line("radius_m", toml_number(p.geometry.radius_m));
    if (p.geometry.kind == GeometryKind::kConePlate) {
      line("cone_angle_rad", toml_number(p.geometry.cone_angle_rad));
    } else {
      line("gap_m", toml_number(p.geometry.gap_m));
    }
  }
  if (p.direct) {
    out += "\n[channels.stress]\n";
    line("column", toml_string(p.direct_channels.stress_column));
    if (p.direct_channels.stress_offset_given) {
      line("offset_Pa", toml_offset(p.direct_channels.stress_offset));
    }
    if (p.direct_channels.time_constant_given) {
      line("time_constant_s", toml_number(p.direct_channels.time_constant_s));
    }
    out += "\n[channels.strain]\n";
    line("column", toml_string(p.direct_channels.strain_column));
  } else {
    out += "\n[channels.torque]\n";
    line("column", toml_string(p.torque.column));
    line("gain_N_m_per_V", toml_number(p.torque.gain_N_m_per_V));
    line("offset_V", toml_offset(p.torque.offset));
    if (p.torque.time_constant_given) {
      line("time_constant_s", toml_number(p.torque.time_constant_s));
    }
    out += "\n[channels.strain]\n";
    line("column", toml_string(p.strain.column));
    line("gain_rad_per_V", toml_number(p.strain.gain_rad_per_V));
    line("offset_V", toml_offset(p.strain.offset));
  }
  if (!p.time_column.empty()) {
    out += "\n[channels.time]\n";
    line("column", toml_string(p.time_column));
  }
  if (p.solvent) {
    const SolventSpec& s = *p.solvent;
    out += "\n[solvent]\n";
    line("model", toml_string(s.model));
    if (s.model == "constant") {
      line("eta0_Pa_s", toml_number(s.eta0_Pa_s));
    } else if (s.model == "arrhenius") {
      line("eta_ref_Pa_s", toml_number(s.eta_ref_Pa_s));
      line("T_ref_C", toml_number(s.T_ref_C));
      line("Ea_over_R_K", toml_number(s.Ea_over_R_K));
    } else if (s.model == "vft") {
      line("A_Pa_s", toml_number(s.A_Pa_s));
      line("B_K", toml_number(s.B_K));
      line("T0_K", toml_number(s.T0_K));
    } else {
      line("glycerol_mass_fraction", toml_number(s.glycerol_mass_fraction));
    }
  }
  return out;
}

Status save_profile(const InstrumentProfile& profile, const std::filesystem::path& path) {
  auto text = format_profile(profile);
  if (!text) return text.error().with_context(path.string());
  return write_file_atomic(path, *text);
}

std::string_view direct_stress_strain_profile_toml() {
  return R"([instrument]
name = "direct stress and strain"
valid_from = 2015-01-01
version = 1

[channels.stress]
column = "stress_Pa"
time_constant_s = 0.0

[channels.strain]
column = "strain"

[channels.time]
column = "time_s"
)";
}

Expected<InstrumentProfile> direct_stress_strain_profile() {
  return parse_profile(direct_stress_strain_profile_toml(), "direct_stress_strain.toml (built in)");
}

}  // namespace shearrev::calibration
