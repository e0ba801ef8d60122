// The TOML options file of `shearrev simulate` and `shearrev sweep` (see sim_config.hpp).
#include "runs/sim_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/sha256.hpp"

namespace shearrev::runs {
namespace {
using nlohmann::json;

/// Reads typed values from a TOML table, naming the file and key in every error, and rejects
/// keys nobody reads.
class KeyReader {
 public:
  KeyReader(const toml::table& table, std::string file, std::string section)
      : table_(table), file_(std::move(file)), section_(std::move(section)) {}

  template <class T>
  Status get(const char* key, T& value) {
    used_.push_back(key);
    const toml::node* node = table_.get(key);
    if (node == nullptr) return Status::ok();
    if constexpr (std::is_same_v<T, bool>) {
      if (auto v = node->value<bool>()) {
        value = *v;
        return Status::ok();
      }
      return type_error(key, *node, "true or false");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (auto v = node->value<std::string>()) {
        value = *v;
        return Status::ok();
      }
      return type_error(key, *node, "a string");
    } else if constexpr (std::is_integral_v<T>) {
      if (node->is_integer()) {
        const auto v = node->as_integer()->get();
        if (v < 0 && std::is_unsigned_v<T>) return type_error(key, *node, "an integer >= 0");
        value = static_cast<T>(v);
        return Status::ok();
      }
      return type_error(key, *node, "an integer");
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      const toml::array* arr = node->as_array();
      if (arr == nullptr) return type_error(key, *node, "an array of numbers");
      value.clear();
      for (const auto& el : *arr) {
        auto v = el.value<double>();
        if (!v) return type_error(key, el, "an array of numbers");
        value.push_back(*v);
      }
      return Status::ok();
    } else {
      if (auto v = node->value<double>()) {
        value = *v;
        return Status::ok();
      }
      return type_error(key, *node, "a number");
    }
  }

  Status check_unknown() const {
    for (const auto& [k, v] : table_) {
      const std::string key(k.str());
      if (std::find(used_.begin(), used_.end(), key) == used_.end()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}:{}:{}: unknown key '{}.{}' (see data/sim/README.md)", file_,
                          v.source().begin.line, v.source().begin.column, section_, key);
      }
    }
    return Status::ok();
  }

  [[nodiscard]] Error wrap(const Error& e, const char* key) const {
    const toml::node* node = table_.get(key);
    const int line = node != nullptr ? static_cast<int>(node->source().begin.line) : 0;
    return Error{e.code, fmt::format("{}:{}: {}.{}: {}", file_, line, section_, key, e.message)};
  }

 private:
  Error type_error(const char* key, const toml::node& node, const char* expected) const {
    return make_error(ErrorCode::kInvalidArgument, "{}:{}:{}: {}.{} must be {}", file_,
                      node.source().begin.line, node.source().begin.column, section_, key,
                      expected);
  }
  const toml::table& table_;
  std::string file_;
  std::string section_;
  std::vector<std::string> used_;
};

}  // namespace

/// Applies `--set key=value` (key `section.name`, or `name` meaning `simulation.name`; value in
/// TOML syntax, e.g. phi=0.55, friction="none", shear_rates=[0.1,1]).
Status apply_override(toml::table& root, const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--set '{}': expected key=value (e.g. --set phi=0.55)", text);
  }
  std::string key = text.substr(0, eq);
  std::string value = text.substr(eq + 1);
  std::string section = "simulation";
  if (auto dot = key.find('.'); dot != std::string::npos) {
    section = key.substr(0, dot);
    key = key.substr(dot + 1);
  }
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    // Bare words are strings: --set friction=none.
    try {
      parsed = toml::parse("v = \"" + value + "\"");
    } catch (const toml::parse_error& e) {
      return make_error(ErrorCode::kParse, "--set '{}': value is not valid TOML: {}", text,
                        std::string(e.description()));
    }
  }
  if (!root.contains(section)) root.insert(section, toml::table{});
  toml::table* t = root[section].as_table();
  if (t == nullptr) {
    return make_error(ErrorCode::kInvalidArgument, "--set '{}': '{}' is not a table", text,
                      section);
  }
  t->insert_or_assign(key, *parsed.get("v"));
  return Status::ok();
}

Expected<toml::table> parse_toml_file(const std::string& path) {
  try {
    return toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    return make_error(ErrorCode::kParse, "{}:{}:{}: {}", path, e.source().begin.line,
                      e.source().begin.column, std::string(e.description()));
  }
}

Expected<SimulationConfig> load_config(const std::string& path,
                                       const std::vector<std::string>& overrides) {
  SHEARREV_ASSIGN_OR_RETURN(toml::table root, parse_toml_file(path));
  for (const auto& o : overrides) SHEARREV_RETURN_IF_ERROR(apply_override(root, o));
  return config_from_table(root, path);
}

Expected<SimulationConfig> config_from_table(const toml::table& root, const std::string& path) {
  for (const auto& [k, v] : root) {
    const std::string key(k.str());
    if (key != "simulation" && key != "virtual_daq" && key != "restart") {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}:{}: unknown table '[{}]' (expected [simulation], [virtual_daq], "
                        "[restart])",
                        path, v.source().begin.line, key);
    }
  }
  SimulationConfig c;
  auto& p = c.params;
  auto& q = c.protocol;
  const toml::table empty;
  const toml::table* sim_table = root["simulation"].as_table();
  KeyReader r(sim_table != nullptr ? *sim_table : empty, path, "simulation");
  std::string friction(sim::to_string(p.friction));
  std::string solver(sim::to_string(p.solver));
  std::string ordering(sim::to_string(p.ordering));
  std::string corrector(sim::to_string(p.corrector));
  std::string protocol(sim::to_string(q.protocol));
  std::string stiffness = p.stiffness_scaling == sim::StiffnessScaling::kRate ? "rate" : "fixed";
  std::string lubrication = "tangential";
  std::string dashpot(sim::to_string(p.dashpot));
  std::string lubrication_stress(sim::to_string(p.lubrication_stress));
  std::string tangential_springs(sim::to_string(p.tangential_springs));
  SHEARREV_RETURN_IF_ERROR(r.get("n_particles", p.n_particles));
  SHEARREV_RETURN_IF_ERROR(r.get("phi", p.volume_fraction));
  SHEARREV_RETURN_IF_ERROR(r.get("size_ratio", p.size_ratio));
  SHEARREV_RETURN_IF_ERROR(r.get("large_volume_share", p.large_volume_share));
  SHEARREV_RETURN_IF_ERROR(r.get("seed", p.seed));
  SHEARREV_RETURN_IF_ERROR(r.get("friction", friction));
  SHEARREV_RETURN_IF_ERROR(r.get("mu", p.friction_coefficient));
  SHEARREV_RETURN_IF_ERROR(r.get("critical_load", p.critical_load));
  SHEARREV_RETURN_IF_ERROR(r.get("kn", p.normal_stiffness));
  SHEARREV_RETURN_IF_ERROR(r.get("overlap_target", p.overlap_target));
  SHEARREV_RETURN_IF_ERROR(r.get("kt_ratio", p.tangential_stiffness_ratio));
  SHEARREV_RETURN_IF_ERROR(r.get("stiffness_scaling", stiffness));
  SHEARREV_RETURN_IF_ERROR(r.get("dashpot", dashpot));
  SHEARREV_RETURN_IF_ERROR(r.get("contact_relaxation_time", p.contact_relaxation_time));
  SHEARREV_RETURN_IF_ERROR(r.get("repulsion", p.repulsion));
  SHEARREV_RETURN_IF_ERROR(r.get("repulsive_force", p.repulsive_force));
  SHEARREV_RETURN_IF_ERROR(r.get("debye_length", p.debye_length));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication", lubrication));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication_regularization", p.lubrication_regularization));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication_cutoff", p.lubrication_cutoff));
  SHEARREV_RETURN_IF_ERROR(r.get("drag_coefficient", p.drag_coefficient));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication_stress", lubrication_stress));
  SHEARREV_RETURN_IF_ERROR(r.get("max_displacement", p.max_displacement));
  SHEARREV_RETURN_IF_ERROR(r.get("dt_max", p.dt_max));
  SHEARREV_RETURN_IF_ERROR(r.get("dt_min", p.dt_min));
  SHEARREV_RETURN_IF_ERROR(r.get("tangential_springs", tangential_springs));
  SHEARREV_RETURN_IF_ERROR(r.get("verlet_skin", p.verlet_skin));
  SHEARREV_RETURN_IF_ERROR(r.get("solver", solver));
  SHEARREV_RETURN_IF_ERROR(r.get("ordering", ordering));
  SHEARREV_RETURN_IF_ERROR(r.get("corrector", corrector));
  SHEARREV_RETURN_IF_ERROR(r.get("corrector_tolerance", p.corrector_tolerance));
  SHEARREV_RETURN_IF_ERROR(r.get("corrector_max_iterations", p.corrector_max_iterations));
  SHEARREV_RETURN_IF_ERROR(r.get("refactor_iterations", p.refactor_iterations));
  SHEARREV_RETURN_IF_ERROR(r.get("jacobi_max_iterations", p.jacobi_max_iterations));
  SHEARREV_RETURN_IF_ERROR(r.get("threads", p.threads));
  SHEARREV_RETURN_IF_ERROR(r.get("overlap_warning", p.overlap_warning));
  SHEARREV_RETURN_IF_ERROR(r.get("protocol", protocol));
  SHEARREV_RETURN_IF_ERROR(r.get("shear_rate", q.shear_rate));
  SHEARREV_RETURN_IF_ERROR(r.get("shear_rates", q.shear_rates));
  SHEARREV_RETURN_IF_ERROR(r.get("strain", q.strain));
  SHEARREV_RETURN_IF_ERROR(r.get("reversals", q.reversals));
  SHEARREV_RETURN_IF_ERROR(r.get("equilibration_strain", q.equilibration_strain));
  SHEARREV_RETURN_IF_ERROR(r.get("output_interval", q.output_interval));
  SHEARREV_RETURN_IF_ERROR(r.get("first_log_strain", q.first_log_strain));
  SHEARREV_RETURN_IF_ERROR(r.get("log_outputs_per_decade", q.log_outputs_per_decade));
  SHEARREV_RETURN_IF_ERROR(r.get("blocks", q.blocks));
  SHEARREV_RETURN_IF_ERROR(r.get("window_samples", q.window_samples));
  SHEARREV_RETURN_IF_ERROR(r.get("checkpoint_interval_s", c.checkpoint_interval_s));
  SHEARREV_RETURN_IF_ERROR(r.check_unknown());
  if (!(std::isfinite(c.checkpoint_interval_s) && c.checkpoint_interval_s >= 0.0)) {
    return r.wrap(make_error(ErrorCode::kInvalidArgument,
                             "{} must be >= 0 s (0: checkpoints only at the end and on a signal)",
                             c.checkpoint_interval_s),
                  "checkpoint_interval_s");
  }
  {
    auto f = sim::parse_friction_model(friction);
    if (!f) return r.wrap(f.error(), "friction");
    p.friction = *f;
    auto s = sim::parse_linear_solver(solver);
    if (!s) return r.wrap(s.error(), "solver");
    p.solver = *s;
    auto o = sim::parse_ordering(ordering);
    if (!o) return r.wrap(o.error(), "ordering");
    p.ordering = *o;
    auto cs = sim::parse_corrector(corrector);
    if (!cs) return r.wrap(cs.error(), "corrector");
    p.corrector = *cs;
    auto dp = sim::parse_dashpot(dashpot);
    if (!dp) return r.wrap(dp.error(), "dashpot");
    p.dashpot = *dp;
    auto ls = sim::parse_lubrication_stress(lubrication_stress);
    if (!ls) return r.wrap(ls.error(), "lubrication_stress");
    p.lubrication_stress = *ls;
    auto ts = sim::parse_tangential_springs(tangential_springs);
    if (!ts) return r.wrap(ts.error(), "tangential_springs");
    p.tangential_springs = *ts;
    auto pr = sim::parse_protocol(protocol);
    if (!pr) return r.wrap(pr.error(), "protocol");
    q.protocol = *pr;
    if (stiffness == "rate") {
      p.stiffness_scaling = sim::StiffnessScaling::kRate;
    } else if (stiffness == "fixed") {
      p.stiffness_scaling = sim::StiffnessScaling::kFixed;
    } else {
      return r.wrap(make_error(ErrorCode::kInvalidArgument,
                               "'{}' is not a scaling (expected \"rate\" or \"fixed\")", stiffness),
                    "stiffness_scaling");
    }
    if (lubrication == "tangential") {
      p.lubrication = sim::LubricationModel::kTangential;
    } else if (lubrication == "normal") {
      p.lubrication = sim::LubricationModel::kNormal;
    } else {
      return r.wrap(
          make_error(ErrorCode::kInvalidArgument,
                     "'{}' is not a model (expected \"tangential\" or \"normal\")", lubrication),
          "lubrication");
    }
  }
  if (Status s = p.validate(); !s) return Error{s.error().code, path + ": " + s.error().message};
  if (Status s = q.validate(); !s) return Error{s.error().code, path + ": " + s.error().message};

  const toml::table* daq_table = root["virtual_daq"].as_table();
  KeyReader d(daq_table != nullptr ? *daq_table : empty, path, "virtual_daq");
  SHEARREV_RETURN_IF_ERROR(d.get("radius_m", c.si.radius_m));
  SHEARREV_RETURN_IF_ERROR(d.get("eta0_Pa_s", c.si.solvent_viscosity_pa_s));
  SHEARREV_RETURN_IF_ERROR(d.get("critical_load_N", c.si.force_n));
  SHEARREV_RETURN_IF_ERROR(d.check_unknown());
  for (auto [name, v] :
       {std::pair{"radius_m", c.si.radius_m}, std::pair{"eta0_Pa_s", c.si.solvent_viscosity_pa_s},
        std::pair{"critical_load_N", c.si.force_n}}) {
    if (!(std::isfinite(v) && v > 0.0)) {
      return make_error(ErrorCode::kInvalidArgument, "{}: virtual_daq.{} = {} must be > 0", path,
                        name, v);
    }
  }
  const toml::table* restart_table = root["restart"].as_table();
  KeyReader rs(restart_table != nullptr ? *restart_table : empty, path, "restart");
  SHEARREV_RETURN_IF_ERROR(rs.get("input", c.restart));
  SHEARREV_RETURN_IF_ERROR(rs.check_unknown());

  c.effective = {{"n_particles", p.n_particles},
                 {"phi", p.volume_fraction},
                 {"size_ratio", p.size_ratio},
                 {"large_volume_share", p.large_volume_share},
                 {"seed", p.seed},
                 {"friction", sim::to_string(p.friction)},
                 {"mu", p.friction_coefficient},
                 {"critical_load", p.critical_load},
                 {"kn", p.normal_stiffness},
                 {"overlap_target", p.overlap_target},
                 {"kt_ratio", p.tangential_stiffness_ratio},
                 {"stiffness_scaling", stiffness},
                 {"dashpot", sim::to_string(p.dashpot)},
                 {"contact_relaxation_time", p.contact_relaxation_time},
                 {"repulsion", p.repulsion},
                 {"repulsive_force", p.repulsive_force},
                 {"debye_length", p.debye_length},
                 {"lubrication", lubrication},
                 {"lubrication_regularization", p.lubrication_regularization},
                 {"lubrication_cutoff", p.lubrication_cutoff},
                 {"drag_coefficient", p.drag_coefficient},
                 {"lubrication_stress", sim::to_string(p.lubrication_stress)},
                 {"max_displacement", p.max_displacement},
                 {"dt_max", p.dt_max},
                 {"dt_min", p.dt_min},
                 {"tangential_springs", sim::to_string(p.tangential_springs)},
                 {"verlet_skin", p.verlet_skin},
                 {"solver", sim::to_string(p.solver)},
                 {"ordering", sim::to_string(p.ordering)},
                 {"corrector", sim::to_string(p.corrector)},
                 {"corrector_tolerance", p.corrector_tolerance},
                 {"corrector_max_iterations", p.corrector_max_iterations},
                 {"refactor_iterations", p.refactor_iterations},
                 {"jacobi_max_iterations", p.jacobi_max_iterations},
                 {"threads", p.threads},
                 {"overlap_warning", p.overlap_warning},
                 {"protocol", sim::to_string(q.protocol)},
                 {"shear_rate", q.shear_rate},
                 {"shear_rates", q.shear_rates},
                 {"strain", q.strain},
                 {"reversals", q.reversals},
                 {"equilibration_strain", q.equilibration_strain},
                 {"output_interval", q.output_interval},
                 {"first_log_strain", q.first_log_strain},
                 {"log_outputs_per_decade", q.log_outputs_per_decade},
                 {"blocks", q.blocks},
                 {"window_samples", q.window_samples},
                 {"checkpoint_interval_s", c.checkpoint_interval_s}};
  return c;
}

json canonical_config(const SimulationConfig& c) {
  json j;
  j["simulation"] = c.effective;
  j["simulation"].erase("checkpoint_interval_s");  // when to save does not change results
  j["virtual_daq"] = {{"radius_m", c.si.radius_m},
                      {"eta0_Pa_s", c.si.solvent_viscosity_pa_s},
                      {"critical_load_N", c.si.force_n}};
  j["restart"] = c.restart;
  return j;
}

std::vector<std::string> config_differences(const json& a, const json& b) {
  std::vector<std::string> out;
  auto value = [](const json& j) { return j.is_null() ? std::string("(unset)") : j.dump(); };
  auto compare = [&](const std::string& where, const json& x, const json& y) {
    if (!x.is_object() || !y.is_object()) {
      if (x != y) out.push_back(fmt::format("{}: {} vs {}", where, value(x), value(y)));
      return;
    }
    std::vector<std::string> keys;
    for (const auto& [k, v] : x.items()) keys.push_back(k);
    for (const auto& [k, v] : y.items()) {
      if (!x.contains(k)) keys.push_back(k);
    }
    for (const auto& k : keys) {
      const json xv = x.contains(k) ? x[k] : json();
      const json yv = y.contains(k) ? y[k] : json();
      if (xv != yv) out.push_back(fmt::format("{}.{}: {} vs {}", where, k, value(xv), value(yv)));
    }
  };
  const json empty = json::object();
  if (!a.is_object() || !b.is_object()) {
    out.push_back("the configuration is not a JSON object");
    return out;
  }
  std::vector<std::string> sections;
  for (const auto& [k, v] : a.items()) sections.push_back(k);
  for (const auto& [k, v] : b.items()) {
    if (!a.contains(k)) sections.push_back(k);
  }
  for (const auto& k : sections) {
    if (k == "restart") continue;
    compare(k, a.contains(k) ? a[k] : empty, b.contains(k) ? b[k] : empty);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string options_sha256(const SimulationConfig& c) {
  return sha256_hex(canonical_config(c).dump());
}

}  // namespace shearrev::runs
