// shearrev simulate CONFIG.toml --out DIR [--set key=value ...] [--restart FILE.h5]
// Runs the embedded critical-load-model simulator (lib/sim; physics.md §6) with a TOML options
// file and writes, atomically, into DIR:
//   summary.json     schema "shearrev.simulation.v1": steady results, reversal read-off and
//                    direct split, run figures, provenance, virtual DAQ description
//   samples.csv      every output sample (strain, eta_r and every stress part, N1, N2, ...)
//   virtual_daq.csv  time_s, strain, stress_Pa (+ direct split) in SI for the chosen a, eta0, F
//   flowcurve.csv    sweeps: shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,
//                    eta_contact,eta_repulsion
//   initial.h5, restart.h5  configurations (positions, radii, box strain, contact history and
//                    neighbour-list bookkeeping) from which `--restart` continues exactly
// Every key is documented in data/sim/README.md with its default.
#include <fmt/format.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "calibration/calibrated_trace.hpp"
#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "reversal/analysis.hpp"
#include "sim/protocol.hpp"
#include "sim/units.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct SimulateCommandOptions {
  std::string config;
  std::string out;
  std::vector<std::string> overrides;
  std::string restart;
  bool no_progress = false;
};

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Everything a config file sets.
struct SimulationConfig {
  sim::SimulationParams params;
  sim::ProtocolParams protocol;
  sim::SiUnits si{.radius_m = 0.7e-6, .solvent_viscosity_pa_s = 1.78, .force_n = 0.5e-12};
  std::string restart;
  json effective;  ///< every key with its effective value (provenance)
};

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

Expected<SimulationConfig> load_config(const std::string& path,
                                       const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    return make_error(ErrorCode::kParse, "{}:{}:{}: {}", path, e.source().begin.line,
                      e.source().begin.column, std::string(e.description()));
  }
  for (const auto& o : overrides) SHEARREV_RETURN_IF_ERROR(apply_override(root, o));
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
  std::string protocol(sim::to_string(q.protocol));
  std::string stiffness = p.stiffness_scaling == sim::StiffnessScaling::kRate ? "rate" : "fixed";
  std::string lubrication = "tangential";
  SHEARREV_RETURN_IF_ERROR(r.get("n_particles", p.n_particles));
  SHEARREV_RETURN_IF_ERROR(r.get("phi", p.volume_fraction));
  SHEARREV_RETURN_IF_ERROR(r.get("size_ratio", p.size_ratio));
  SHEARREV_RETURN_IF_ERROR(r.get("large_volume_share", p.large_volume_share));
  SHEARREV_RETURN_IF_ERROR(r.get("seed", p.seed));
  SHEARREV_RETURN_IF_ERROR(r.get("friction", friction));
  SHEARREV_RETURN_IF_ERROR(r.get("mu", p.friction_coefficient));
  SHEARREV_RETURN_IF_ERROR(r.get("critical_load", p.critical_load));
  SHEARREV_RETURN_IF_ERROR(r.get("kn", p.normal_stiffness));
  SHEARREV_RETURN_IF_ERROR(r.get("kt_ratio", p.tangential_stiffness_ratio));
  SHEARREV_RETURN_IF_ERROR(r.get("stiffness_scaling", stiffness));
  SHEARREV_RETURN_IF_ERROR(r.get("repulsion", p.repulsion));
  SHEARREV_RETURN_IF_ERROR(r.get("repulsive_force", p.repulsive_force));
  SHEARREV_RETURN_IF_ERROR(r.get("debye_length", p.debye_length));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication", lubrication));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication_regularization", p.lubrication_regularization));
  SHEARREV_RETURN_IF_ERROR(r.get("lubrication_cutoff", p.lubrication_cutoff));
  SHEARREV_RETURN_IF_ERROR(r.get("drag_coefficient", p.drag_coefficient));
  SHEARREV_RETURN_IF_ERROR(r.get("max_displacement", p.max_displacement));
  SHEARREV_RETURN_IF_ERROR(r.get("dt_max", p.dt_max));
  SHEARREV_RETURN_IF_ERROR(r.get("dt_min", p.dt_min));
  SHEARREV_RETURN_IF_ERROR(r.get("verlet_skin", p.verlet_skin));
  SHEARREV_RETURN_IF_ERROR(r.get("solver", solver));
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
  SHEARREV_RETURN_IF_ERROR(r.check_unknown());
  {
    auto f = sim::parse_friction_model(friction);
    if (!f) return r.wrap(f.error(), "friction");
    p.friction = *f;
    auto s = sim::parse_linear_solver(solver);
    if (!s) return r.wrap(s.error(), "solver");
    p.solver = *s;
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
                 {"kt_ratio", p.tangential_stiffness_ratio},
                 {"stiffness_scaling", stiffness},
                 {"repulsion", p.repulsion},
                 {"repulsive_force", p.repulsive_force},
                 {"debye_length", p.debye_length},
                 {"lubrication", lubrication},
                 {"lubrication_regularization", p.lubrication_regularization},
                 {"lubrication_cutoff", p.lubrication_cutoff},
                 {"drag_coefficient", p.drag_coefficient},
                 {"max_displacement", p.max_displacement},
                 {"dt_max", p.dt_max},
                 {"dt_min", p.dt_min},
                 {"verlet_skin", p.verlet_skin},
                 {"solver", sim::to_string(p.solver)},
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
                 {"blocks", q.blocks}};
  return c;
}

// --- simulation state <-> Dataset (HDF5 through lib/io) ------------------------------------
constexpr const char* kStateSchema = "shearrev.sim_state.v1";


Dataset state_to_dataset(const sim::SimulationState& s) {
  Dataset d;
  d.format = "hdf5";
  d.properties.set("schema", kStateSchema);
  auto exact = [](double v) { return fmt::format("{}", v); };  // shortest round-trip form
  d.properties.set("box_lx", exact(s.box_size.x));
  d.properties.set("box_ly", exact(s.box_size.y));
  d.properties.set("box_lz", exact(s.box_size.z));
  d.properties.set("strain", exact(s.strain));
  d.properties.set("time", exact(s.time));
  d.properties.set("steps", std::to_string(s.steps));
  d.properties.set("list_strain", exact(s.list_strain));
  d.properties.set("strain_travel", exact(s.strain_travel));
  d.properties.set("units", "length a (small radius), time 1/gammadot0 (see lib/sim/units.hpp)");
  const std::size_t n = s.size();
  auto column = [&](const std::vector<sim::Vec3>& v, int k) {
    std::vector<double> out(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) out[i] = k == 0 ? v[i].x : k == 1 ? v[i].y : v[i].z;
    return out;
  };
  Block particles;
  particles.name = "particles";
  particles.channels.push_back(make_channel("x", column(s.positions, 0), "a"));
  particles.channels.push_back(make_channel("y", column(s.positions, 1), "a"));
  particles.channels.push_back(make_channel("z", column(s.positions, 2), "a"));
  particles.channels.push_back(make_channel("radius", s.radii, "a"));
  const bool has_list = s.list_positions.size() == n && s.nonaffine_displacement.size() == n;
  if (has_list) {
    particles.channels.push_back(make_channel("list_x", column(s.list_positions, 0), "a"));
    particles.channels.push_back(make_channel("list_y", column(s.list_positions, 1), "a"));
    particles.channels.push_back(make_channel("list_z", column(s.list_positions, 2), "a"));
    particles.channels.push_back(
        make_channel("nonaffine_x", column(s.nonaffine_displacement, 0), "a"));
    particles.channels.push_back(
        make_channel("nonaffine_y", column(s.nonaffine_displacement, 1), "a"));
    particles.channels.push_back(
        make_channel("nonaffine_z", column(s.nonaffine_displacement, 2), "a"));
  }
  d.blocks.push_back(std::move(particles));
  Block contacts;
  contacts.name = "contacts";
  std::vector<double> first, second, tx, ty, tz;
  for (const auto& c : s.contacts) {
    first.push_back(c.first);
    second.push_back(c.second);
    tx.push_back(c.tangential_displacement.x);
    ty.push_back(c.tangential_displacement.y);
    tz.push_back(c.tangential_displacement.z);
  }
  contacts.channels.push_back(make_channel("first", std::move(first)));
  contacts.channels.push_back(make_channel("second", std::move(second)));
  contacts.channels.push_back(make_channel("xi_t_x", std::move(tx), "a"));
  contacts.channels.push_back(make_channel("xi_t_y", std::move(ty), "a"));
  contacts.channels.push_back(make_channel("xi_t_z", std::move(tz), "a"));
  d.blocks.push_back(std::move(contacts));
  return d;
}

Expected<sim::SimulationState> state_from_dataset(const Dataset& d, const std::string& file) {
  auto prop = [&](const char* key) -> Expected<double> {
    auto v = d.properties.get_number(key);
    if (!v) {
      return make_error(ErrorCode::kNotFound, "{}: restart property '{}' missing or not numeric",
                        file, key);
    }
    return *v;
  };
  if (d.properties.get("schema") != std::optional<std::string>(kStateSchema)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: not a simulation state (property schema != \"{}\")", file, kStateSchema);
  }
  sim::SimulationState s;
  SHEARREV_ASSIGN_OR_RETURN(s.box_size.x, prop("box_lx"));
  SHEARREV_ASSIGN_OR_RETURN(s.box_size.y, prop("box_ly"));
  SHEARREV_ASSIGN_OR_RETURN(s.box_size.z, prop("box_lz"));
  SHEARREV_ASSIGN_OR_RETURN(s.strain, prop("strain"));
  SHEARREV_ASSIGN_OR_RETURN(s.time, prop("time"));
  SHEARREV_ASSIGN_OR_RETURN(s.list_strain, prop("list_strain"));
  SHEARREV_ASSIGN_OR_RETURN(s.strain_travel, prop("strain_travel"));
  SHEARREV_ASSIGN_OR_RETURN(const double steps, prop("steps"));
  s.steps = static_cast<std::uint64_t>(steps);
  const Block* particles = nullptr;
  const Block* contacts = nullptr;
  for (const auto& b : d.blocks) {
    if (b.name == "particles") particles = &b;
    if (b.name == "contacts") contacts = &b;
  }
  if (particles == nullptr || contacts == nullptr) {
    return make_error(ErrorCode::kNotFound, "{}: restart needs blocks 'particles' and 'contacts'",
                      file);
  }
  auto col = [&](const Block& b, const char* name) -> Expected<const std::vector<double>*> {
    SHEARREV_ASSIGN_OR_RETURN(const Channel* ch, require_channel(b, name, file));
    return &ch->samples;
  };
  SHEARREV_ASSIGN_OR_RETURN(const auto* x, col(*particles, "x"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* y, col(*particles, "y"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* z, col(*particles, "z"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* radius, col(*particles, "radius"));
  const std::size_t n = x->size();
  if (y->size() != n || z->size() != n || radius->size() != n) {
    return make_error(ErrorCode::kCorrupt, "{}: particle channels differ in length", file);
  }
  s.radii = *radius;
  for (std::size_t i = 0; i < n; ++i) s.positions.push_back({(*x)[i], (*y)[i], (*z)[i]});
  if (particles->find_channel("list_x") != nullptr) {
    SHEARREV_ASSIGN_OR_RETURN(const auto* lx, col(*particles, "list_x"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* ly, col(*particles, "list_y"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* lz, col(*particles, "list_z"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* nx, col(*particles, "nonaffine_x"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* ny, col(*particles, "nonaffine_y"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* nz, col(*particles, "nonaffine_z"));
    if (lx->size() != n || ly->size() != n || lz->size() != n || nx->size() != n ||
        ny->size() != n || nz->size() != n) {
      return make_error(ErrorCode::kCorrupt, "{}: neighbour-list channels differ in length", file);
    }
    for (std::size_t i = 0; i < n; ++i) {
      s.list_positions.push_back({(*lx)[i], (*ly)[i], (*lz)[i]});
      s.nonaffine_displacement.push_back({(*nx)[i], (*ny)[i], (*nz)[i]});
    }
  }
  SHEARREV_ASSIGN_OR_RETURN(const auto* first, col(*contacts, "first"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* second, col(*contacts, "second"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* tx, col(*contacts, "xi_t_x"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* ty, col(*contacts, "xi_t_y"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* tz, col(*contacts, "xi_t_z"));
  for (std::size_t k = 0; k < first->size(); ++k) {
    const double i = (*first)[k];
    const double j = (*second)[k];
    if (!(i >= 0 && j > i && j < static_cast<double>(n)) || i != std::floor(i) ||
        j != std::floor(j) || k >= second->size() || k >= tx->size() || k >= ty->size() ||
        k >= tz->size()) {
      return make_error(ErrorCode::kCorrupt, "{}: contact {} has invalid particle indices", file,
                        k);
    }
    s.contacts.push_back({static_cast<std::int32_t>(i),
                          static_cast<std::int32_t>(j),
                          {(*tx)[k], (*ty)[k], (*tz)[k]}});
  }
  return s;
}

// --- outputs -----------------------------------------------------------------------------
Dataset virtual_daq_dataset(const sim::RunResult& r, const sim::SiUnits& si) {
  const double t_unit = si.time_unit_s();
  const double s_unit = si.stress_unit_pa();
  std::vector<double> t, strain, stress, hydro, contact, repulsion, hydro_src, contact_src,
      repulsion_src;
  for (const auto& row : r.samples) {
    const auto& s = row.stress;
    t.push_back(s.time * t_unit);
    strain.push_back(s.strain);
    stress.push_back(s.total.xz * s_unit);
    hydro.push_back(s.by_type.hydrodynamic.xz * s_unit);
    contact.push_back(s.by_type.contact.xz * s_unit);
    repulsion.push_back(s.by_type.repulsion.xz * s_unit);
    hydro_src.push_back(s.by_source.hydrodynamic.xz * s_unit);
    contact_src.push_back(s.by_source.contact.xz * s_unit);
    repulsion_src.push_back(s.by_source.repulsion.xz * s_unit);
  }
  Dataset d;
  d.format = "csv";
  d.properties.set("source", "shearrev simulate (virtual DAQ)");
  d.properties.set("eta0_Pa_s", fmt::format("{}", si.solvent_viscosity_pa_s));
  d.properties.set("radius_m", fmt::format("{}", si.radius_m));
  d.properties.set("critical_load_N", fmt::format("{}", si.force_n));
  Block b;
  b.name = "virtual_daq";
  b.channels.push_back(make_channel("time_s", std::move(t), "s"));
  auto add = [&](const char* name, std::vector<double> v, const char* unit) {
    Channel ch = make_channel(name, std::move(v), unit);
    ch.time_channel = "time_s";
    b.channels.push_back(std::move(ch));
  };
  add("strain", std::move(strain), "");
  add("stress_Pa", std::move(stress), "Pa");
  add("stress_hydro_Pa", std::move(hydro), "Pa");
  add("stress_contact_Pa", std::move(contact), "Pa");
  add("stress_repulsion_Pa", std::move(repulsion), "Pa");
  add("stress_hydro_source_Pa", std::move(hydro_src), "Pa");
  add("stress_contact_source_Pa", std::move(contact_src), "Pa");
  add("stress_repulsion_source_Pa", std::move(repulsion_src), "Pa");
  d.blocks.push_back(std::move(b));
  return d;
}

std::string samples_csv(const sim::RunResult& r) {
  std::string out =
      "segment,leg,segment_strain,strain,time,shear_rate,eta_r,eta_hydro,eta_contact,"
      "eta_repulsion,eta_hydro_source,eta_contact_source,eta_repulsion_source,stress_reduced,"
      "n1,n2,particle_pressure,contact_number,frictional_contact_number,max_overlap,"
      "mean_overlap,power_input,dissipation,elastic_power\n";
  for (const auto& row : r.samples) {
    const auto& s = row.stress;
    out += fmt::format(
        "{},{},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},"
        "{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.6g},{:.6g},{:.6g},{:.6g},{:.10g},{:.10g},"
        "{:.10g}\n",
        row.segment, row.leg, row.segment_strain, s.strain, s.time, s.shear_rate, s.eta_r,
        s.eta_hydro, s.eta_contact, s.eta_repulsion, s.eta_hydro_source, s.eta_contact_source,
        s.eta_repulsion_source, s.stress_reduced, s.n1, s.n2, s.particle_pressure, s.contact_number,
        s.frictional_contact_number, s.max_overlap, s.mean_overlap, s.power_input, s.dissipation,
        s.elastic_power);
  }
  return out;
}

std::string flowcurve_csv(const sim::RunResult& r) {
  std::string out =
      "shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,eta_contact,"
      "eta_repulsion\n";
  for (const auto& s : r.steady) {
    out += fmt::format("{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g}\n", s.shear_rate,
                       s.stress_reduced, s.eta_r, s.eta_r_stderr, s.eta_hydro, s.eta_contact,
                       s.eta_repulsion);
  }
  return out;
}

json steady_json(const sim::SteadyStateResult& s) {
  return {{"shear_rate", s.shear_rate},
          {"stress_reduced", s.stress_reduced},
          {"eta_r", number(s.eta_r)},
          {"eta_r_stderr", number(s.eta_r_stderr)},
          {"eta_hydro", s.eta_hydro},
          {"eta_contact", s.eta_contact},
          {"eta_repulsion", s.eta_repulsion},
          {"by_source",
           {{"eta_hydro", s.eta_hydro_source},
            {"eta_contact", s.eta_contact_source},
            {"eta_repulsion", s.eta_repulsion_source}}},
          {"n1", s.n1},
          {"n2", s.n2},
          {"particle_pressure", s.particle_pressure},
          {"contact_number", s.contact_number},
          {"frictional_contact_number", s.frictional_contact_number},
          {"max_overlap", s.max_overlap},
          {"mean_overlap", s.mean_overlap},
          {"samples", s.samples}};
}

json components_json(const sim::ReversalComponents& c) {
  return {{"eta_hydro_before", c.hydro_before},
          {"eta_contact_before", c.contact_before},
          {"eta_repulsion_before", c.repulsion_before},
          {"eta_hydro_after", c.hydro_after},
          {"eta_contact_after", c.contact_after},
          {"eta_repulsion_after", c.repulsion_after},
          {"eta_hydro_after_stderr", c.hydro_after_stderr},
          {"eta_contact_before_stderr", c.contact_before_stderr}};
}

/// The read-off of lib/reversal on the virtual DAQ trace (as `shearrev reversal` would do on a
/// direct-channel file).
Expected<reversal::ReversalResult> readoff(const Dataset& daq, const SimulationConfig& c) {
  calibration::CalibratedTrace trace;
  const Block& b = daq.blocks.front();
  trace.time_s = b.find_channel("time_s")->samples;
  trace.strain = b.find_channel("strain")->samples;
  trace.stress_Pa = b.find_channel("stress_Pa")->samples;
  trace.motion_start_index = 0;
  trace.motion_end_index = trace.time_s.size();
  trace.motion_start_time_s = 0.0;
  trace.motion_end_time_s = trace.time_s.empty() ? 0.0 : trace.time_s.back();
  trace.stress_per_volt_Pa = 1.0;
  trace.strain_per_volt = 1.0;
  reversal::ReversalOptions o;
  o.eta0_Pa_s = c.si.solvent_viscosity_pa_s;
  o.nominal_rate_1_per_s = c.protocol.shear_rate * c.si.rate_unit_per_s();
  o.lag_mask_time_constants = 0.0;
  // The simulated trace is noise-free but sparse (regular outputs every output_interval of
  // strain): the local-rate fit needs a window of a few regular sample spacings.
  const double spacing_s =
      c.protocol.output_interval / (c.protocol.shear_rate * c.si.rate_unit_per_s());
  o.rate_window_s = 2.5 * spacing_s;
  o.max_rate_window_s = 5.0 * spacing_s;
  // The simulation's outputs are exact (no noise): the steady window is the same last 10 %.
  o.steady_fraction = 0.1;
  return reversal::analyze_reversals(trace, o);
}

void draw_progress(const sim::Progress& p, std::chrono::steady_clock::time_point start) {
  const int width = 30;
  const int filled = static_cast<int>(p.fraction * width + 0.5);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double eta = p.fraction > 1e-6 ? elapsed * (1.0 - p.fraction) / p.fraction : 0.0;
  std::fprintf(stderr, "\r[%s%s] %5.1f%%  strain %.3g  steps %llu  eta_r %.4g  ETA %.0f s  ",
               std::string(static_cast<std::size_t>(filled), '#').c_str(),
               std::string(static_cast<std::size_t>(width - filled), '.').c_str(),
               100.0 * p.fraction, p.strain_travelled, static_cast<unsigned long long>(p.steps),
               p.eta_r, eta);
  std::fflush(stderr);
}

int run_simulate(const SimulateCommandOptions& opt) {
  auto config = load_config(opt.config, opt.overrides);
  if (!config) return report_error(config.error());
  SimulationConfig& c = *config;
  if (!opt.restart.empty()) c.restart = opt.restart;
  std::optional<sim::SimulationState> initial;
  if (!c.restart.empty()) {
    auto ds = io::read_hdf5(c.restart);
    if (!ds) return report_error(ds.error());
    auto st = state_from_dataset(*ds, c.restart);
    if (!st) return report_error(st.error());
    initial = std::move(*st);
  } else {
    auto st = sim::make_random_packing(c.params);
    if (!st) return report_error(st.error());
    initial = std::move(*st);
  }
  const Dataset initial_dataset = state_to_dataset(*initial);
  const fs::path out(opt.out);
  if (Status s = ensure_writable_directory(out); !s) return report_error(s.error());

  const bool tty = !opt.no_progress && ::isatty(2) != 0;
  const auto start = std::chrono::steady_clock::now();
  sim::ProgressCallback progress;
  if (tty) progress = [start](const sim::Progress& p) { draw_progress(p, start); };
  auto result = sim::run_protocol(c.params, c.protocol, std::move(initial), progress);
  if (tty) std::fprintf(stderr, "\n");
  if (!result) return report_error(result.error());
  sim::RunResult& r = *result;
  for (const auto& w : r.warnings) report_warning(w);

  const Dataset daq = virtual_daq_dataset(r, c.si);
  json summary;
  summary["schema"] = "shearrev.simulation.v1";
  summary["steady"] = json::array();
  for (const auto& s : r.steady) summary["steady"].push_back(steady_json(s));
  if (r.reversal.has_value()) {
    json rev;
    json direct = components_json(r.reversal->by_type);
    direct["by_source"] = components_json(r.reversal->by_source);
    direct["reversals"] = r.reversal->reversals;
    rev["direct"] = direct;
    auto ro = readoff(daq, c);
    if (ro) {
      const auto& s = ro->summary;
      rev["readoff"] = {
          {"eta_H", number(s.eta_H)},     {"eta_H_stderr", number(s.eta_H_stderr)},
          {"eta_inf", number(s.eta_inf)}, {"eta_inf_stderr", number(s.eta_inf_stderr)},
          {"eta_C", number(s.eta_C)},     {"eta_C_stderr", number(s.eta_C_stderr)},
          {"n_reversals", s.n_reversals}, {"warnings", ro->warnings}};
      const auto& d = r.reversal->by_type;
      const auto& ds = r.reversal->by_source;
      std::printf(
          "reversal read-off (lib/reversal on virtual_daq.csv): eta_H = %.4g +- %.2g, "
          "eta_inf = %.4g +- %.2g, eta_C = %.4g +- %.2g\n",
          s.eta_H, s.eta_H_stderr, s.eta_inf, s.eta_inf_stderr, s.eta_C, s.eta_C_stderr);
      std::printf(
          "direct split by force type: hydro after = %.4g, contact before = %.4g "
          "(hydro before %.4g, contact after %.4g)\n",
          d.hydro_after, d.contact_before, d.hydro_before, d.contact_after);
      std::printf(
          "direct split by source:     hydro after = %.4g, contact before = %.4g "
          "(hydro before %.4g, contact after %.4g)\n",
          ds.hydro_after, ds.contact_before, ds.hydro_before, ds.contact_after);
      std::printf(
          "read-off vs direct (by type): eta_H/hydro_after = %.3f, "
          "eta_C/(contact_before - contact_after) = %.3f\n",
          s.eta_H / d.hydro_after, s.eta_C / (d.contact_before - d.contact_after));
    } else {
      rev["readoff"] = nullptr;
      rev["readoff_error"] = ro.error().message;
      report_warning("reversal read-off failed: " + ro.error().message);
    }
    summary["reversal"] = rev;
  }
  int threads = 1;
  summary["run"] = {{"wall_s", r.wall_seconds},
                    {"steps", r.diagnostics.steps},
                    {"strain", r.strain_travelled},
                    {"n_particles", c.params.n_particles},
                    {"threads", threads},
                    {"list_rebuilds", r.diagnostics.list_rebuilds},
                    {"factorizations", r.diagnostics.factorizations},
                    {"min_strain_step", r.diagnostics.min_dt},
                    {"max_strain_step", r.diagnostics.max_dt},
                    {"max_overlap", r.diagnostics.max_overlap},
                    {"seconds",
                     {{"neighbors", r.diagnostics.seconds_neighbors},
                      {"assembly", r.diagnostics.seconds_assembly},
                      {"factorize", r.diagnostics.seconds_factorize},
                      {"solve", r.diagnostics.seconds_solve},
                      {"forces_and_stress", r.diagnostics.seconds_forces}}}};
  summary["virtual_daq"] = {{"path", "virtual_daq.csv"},
                            {"eta0_Pa_s", c.si.solvent_viscosity_pa_s},
                            {"radius_m", c.si.radius_m},
                            {"critical_load_N", c.si.force_n},
                            {"rate_unit_per_s", c.si.rate_unit_per_s()},
                            {"stress_unit_Pa", c.si.stress_unit_pa()}};
  summary["warnings"] = r.warnings;
  auto hash = sha256_file(opt.config);
  summary["provenance"] = {{"tool", std::string("shearrev ") + kVersion},
                           {"config", opt.config},
                           {"config_sha256", hash ? *hash : std::string()},
                           {"overrides", opt.overrides},
                           {"restart", c.restart},
                           {"seed", c.params.seed},
                           {"options", c.effective},
                           {"units",
                            "lib/sim/units.hpp: length a, force F_CL, rate "
                            "F_CL/(6 pi eta0 a^2)"}};

  if (Status s = write_file_atomic(out / "summary.json", summary.dump(2) + "\n"); !s) {
    return report_error(s.error());
  }
  if (Status s = write_file_atomic(out / "samples.csv", samples_csv(r)); !s) {
    return report_error(s.error());
  }
  if (c.protocol.protocol == sim::Protocol::kSweep) {
    if (Status s = write_file_atomic(out / "flowcurve.csv", flowcurve_csv(r)); !s) {
      return report_error(s.error());
    }
  }
  io::DelimitedWriteOptions dw;
  dw.write_time_column = false;
  dw.significant_digits = 12;
  Status ws = write_via_temporary(out / "virtual_daq.csv", [&](const fs::path& tmp) {
    return io::write_delimited(daq, tmp, dw);
  });
  if (!ws) return report_error(ws.error());
  const Dataset final_dataset = state_to_dataset(r.final_state);
  for (const auto& [name, ds] :
       {std::pair{"initial.h5", &initial_dataset}, std::pair{"restart.h5", &final_dataset}}) {
    Status hs = write_via_temporary(out / name,
                                    [&](const fs::path& tmp) { return io::write_hdf5(*ds, tmp); });
    if (!hs) return report_error(hs.error());
  }
  std::printf("%s\n", r.brief_report().c_str());
  return 0;
}

}  // namespace

Command setup_simulate(CLI::App& app) {
  auto options = std::make_shared<SimulateCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "simulate", "Run the critical-load-model simulator (steady, reversal or rate sweep)");
  sub->add_option("config", options->config, "TOML options file (keys: data/sim/README.md)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", options->out, "Output directory")->required();
  sub->add_option("--set", options->overrides,
                  "Override a key: --set phi=0.55 --set friction=none (repeatable)");
  sub->add_option("--restart", options->restart,
                  "Continue from a restart.h5 written by an earlier run");
  sub->add_flag("--no-progress", options->no_progress, "Never draw the progress bar");
  return {sub, [options] { return run_simulate(*options); }};
}

}  // namespace shearrev::app
