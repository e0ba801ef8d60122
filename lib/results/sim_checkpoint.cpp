// The simulator's state and checkpoint files as Datasets (see sim_checkpoint.hpp).
#include "results/sim_checkpoint.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace shearrev::results {
namespace {
using nlohmann::json;

/// Writes `s` into `d`: properties and block names carry `prefix` ("" for the state itself,
/// "initial_" for a checkpoint's initial configuration).
void add_state(Dataset& d, const sim::SimulationState& s, const std::string& prefix) {
  auto exact = [](double v) { return fmt::format("{}", v); };  // shortest round-trip form
  d.properties.set(prefix + "box_lx", exact(s.box_size.x));
  d.properties.set(prefix + "box_ly", exact(s.box_size.y));
  d.properties.set(prefix + "box_lz", exact(s.box_size.z));
  d.properties.set(prefix + "strain", exact(s.strain));
  d.properties.set(prefix + "time", exact(s.time));
  d.properties.set(prefix + "steps", std::to_string(s.steps));
  d.properties.set(prefix + "list_strain", exact(s.list_strain));
  d.properties.set(prefix + "strain_travel", exact(s.strain_travel));
  // The corrector's reused factor (CorrectorSolve::kPcgReuse): saved so a restart rebuilds the
  // same (stale) factor and continues bit for bit.
  d.properties.set(prefix + "factor_strain", exact(s.factor_strain));
  d.properties.set(prefix + "last_pcg_iterations", std::to_string(s.last_pcg_iterations));
  // Implicit tangential springs: the last step (the next one's guess follows it) and the held
  // factor's kt dt; its sticking contacts are the block "factor_sticking".
  d.properties.set(prefix + "last_dt", exact(s.last_dt));
  d.properties.set(prefix + "factor_kt_dt", exact(s.factor_kt_dt));
  d.properties.set(prefix + "units",
                   "length a (small radius), time 1/gammadot0 (see lib/sim/units.hpp)");
  const std::size_t n = s.size();
  auto column = [&](const std::vector<sim::Vec3>& v, int k) {
    std::vector<double> out(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) out[i] = k == 0 ? v[i].x : k == 1 ? v[i].y : v[i].z;
    return out;
  };
  Block particles;
  particles.name = prefix + "particles";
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
  if (s.factor_positions.size() == n) {
    particles.channels.push_back(make_channel("factor_x", column(s.factor_positions, 0), "a"));
    particles.channels.push_back(make_channel("factor_y", column(s.factor_positions, 1), "a"));
    particles.channels.push_back(make_channel("factor_z", column(s.factor_positions, 2), "a"));
  }
  d.blocks.push_back(std::move(particles));
  Block contacts;
  contacts.name = prefix + "contacts";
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
  Block sticking;
  sticking.name = prefix + "factor_sticking";
  std::vector<double> sf, ss;
  for (const auto& [i, j] : s.factor_sticking) {
    sf.push_back(i);
    ss.push_back(j);
  }
  sticking.channels.push_back(make_channel("first", std::move(sf)));
  sticking.channels.push_back(make_channel("second", std::move(ss)));
  d.blocks.push_back(std::move(sticking));
}

Expected<sim::SimulationState> read_state(const Dataset& d, const std::string& file,
                                          const std::string& prefix) {
  auto prop = [&](const char* name) -> Expected<double> {
    const std::string key = prefix + name;
    auto v = d.properties.get_number(key);
    if (!v) {
      return make_error(ErrorCode::kNotFound, "{}: restart property '{}' missing or not numeric",
                        file, key);
    }
    return *v;
  };
  sim::SimulationState s;
  SHEARREV_ASSIGN_OR_RETURN(s.box_size.x, prop("box_lx"));
  SHEARREV_ASSIGN_OR_RETURN(s.box_size.y, prop("box_ly"));
  SHEARREV_ASSIGN_OR_RETURN(s.box_size.z, prop("box_lz"));
  SHEARREV_ASSIGN_OR_RETURN(s.strain, prop("strain"));
  SHEARREV_ASSIGN_OR_RETURN(s.time, prop("time"));
  SHEARREV_ASSIGN_OR_RETURN(s.list_strain, prop("list_strain"));
  SHEARREV_ASSIGN_OR_RETURN(s.strain_travel, prop("strain_travel"));
  SHEARREV_ASSIGN_OR_RETURN(const double steps, prop("steps"));
  if (!(steps >= 0.0 && steps < 9.0e15) || steps != std::floor(steps)) {
    return make_error(ErrorCode::kCorrupt, "{}: property {}steps = {} is not a step count", file,
                      prefix, steps);
  }
  s.steps = static_cast<std::uint64_t>(steps);
  for (double v : {s.box_size.x, s.box_size.y, s.box_size.z, s.strain, s.time, s.list_strain,
                   s.strain_travel}) {
    if (!std::isfinite(v)) {
      return make_error(ErrorCode::kCorrupt, "{}: a {}state property is not finite", file, prefix);
    }
  }
  const Block* particles = nullptr;
  const Block* contacts = nullptr;
  const Block* sticking = nullptr;
  for (const auto& b : d.blocks) {
    if (b.name == prefix + "particles") particles = &b;
    if (b.name == prefix + "contacts") contacts = &b;
    if (b.name == prefix + "factor_sticking") sticking = &b;
  }
  // Written since issue 13 (implicit springs); older restart files lack them: 0 = no guess.
  if (d.properties.get_number(prefix + "last_dt")) {
    SHEARREV_ASSIGN_OR_RETURN(s.last_dt, prop("last_dt"));
  }
  if (particles == nullptr || contacts == nullptr) {
    return make_error(ErrorCode::kNotFound,
                      "{}: restart needs blocks '{}particles' and '{}contacts'", file, prefix,
                      prefix);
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
  if (particles->find_channel("factor_x") != nullptr) {
    SHEARREV_ASSIGN_OR_RETURN(const auto* fx, col(*particles, "factor_x"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* fy, col(*particles, "factor_y"));
    SHEARREV_ASSIGN_OR_RETURN(const auto* fz, col(*particles, "factor_z"));
    if (fx->size() != n || fy->size() != n || fz->size() != n) {
      return make_error(ErrorCode::kCorrupt, "{}: factor-position channels differ in length", file);
    }
    for (std::size_t i = 0; i < n; ++i)
      s.factor_positions.push_back({(*fx)[i], (*fy)[i], (*fz)[i]});
    SHEARREV_ASSIGN_OR_RETURN(s.factor_strain, prop("factor_strain"));
    SHEARREV_ASSIGN_OR_RETURN(const double pcg, prop("last_pcg_iterations"));
    if (!(pcg >= 0.0 && pcg <= 1.0e6) || pcg != std::floor(pcg)) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: property {}last_pcg_iterations = {} is not a "
                        "count",
                        file, prefix, pcg);
    }
    s.last_pcg_iterations = static_cast<int>(pcg);
    if (d.properties.get_number(prefix + "factor_kt_dt")) {
      SHEARREV_ASSIGN_OR_RETURN(s.factor_kt_dt, prop("factor_kt_dt"));
    }
    if (sticking != nullptr) {
      SHEARREV_ASSIGN_OR_RETURN(const auto* sf, col(*sticking, "first"));
      SHEARREV_ASSIGN_OR_RETURN(const auto* ss, col(*sticking, "second"));
      if (sf->size() != ss->size()) {
        return make_error(ErrorCode::kCorrupt, "{}: factor_sticking channels differ in length",
                          file);
      }
      for (std::size_t k = 0; k < sf->size(); ++k) {
        const double i = (*sf)[k];
        const double j = (*ss)[k];
        if (!(i >= 0 && j > i && j < static_cast<double>(n)) || i != std::floor(i) ||
            j != std::floor(j)) {
          return make_error(ErrorCode::kCorrupt,
                            "{}: factor_sticking row {} has invalid particle indices", file, k);
        }
        s.factor_sticking.emplace_back(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
      }
    }
  }
  SHEARREV_ASSIGN_OR_RETURN(const auto* first, col(*contacts, "first"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* second, col(*contacts, "second"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* tx, col(*contacts, "xi_t_x"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* ty, col(*contacts, "xi_t_y"));
  SHEARREV_ASSIGN_OR_RETURN(const auto* tz, col(*contacts, "xi_t_z"));
  const std::size_t m = first->size();
  if (second->size() != m || tx->size() != m || ty->size() != m || tz->size() != m) {
    return make_error(ErrorCode::kCorrupt, "{}: {}contacts channels differ in length", file,
                      prefix);
  }
  for (std::size_t k = 0; k < m; ++k) {
    const double i = (*first)[k];
    const double j = (*second)[k];
    if (!(i >= 0 && j > i && j < static_cast<double>(n)) || i != std::floor(i) ||
        j != std::floor(j)) {
      return make_error(ErrorCode::kCorrupt, "{}: contact {} has invalid particle indices", file,
                        k);
    }
    s.contacts.push_back({static_cast<std::int32_t>(i),
                          static_cast<std::int32_t>(j),
                          {(*tx)[k], (*ty)[k], (*tz)[k]}});
  }
  return s;
}

std::string exact(double v) { return fmt::format("{}", v); }  // shortest round-trip form

// --- one field list per struct (names are the checkpoint's channel / property names) --------
void tensor_fields(const char* prefix, sim::SymTensor& t, auto&& f) {
  const std::string p(prefix);
  f((p + "_xx").c_str(), t.xx), f((p + "_yy").c_str(), t.yy), f((p + "_zz").c_str(), t.zz);
  f((p + "_xy").c_str(), t.xy), f((p + "_xz").c_str(), t.xz), f((p + "_yz").c_str(), t.yz);
}

/// Every field of a RunSample, its StressSample included.
void sample_fields(sim::RunSample& r, auto&& f) {
  static_assert(sizeof(sim::SymTensor) == 6 * sizeof(double));
  static_assert(sizeof(sim::StressSample) == (3 + 7 * 6 + 19) * sizeof(double),
                "a field was added to sim::StressSample: add it to sample_fields");
  static_assert(sizeof(sim::RunSample) == sizeof(sim::StressSample) + 3 * sizeof(double),
                "a field was added to sim::RunSample: add it to sample_fields");
  f("segment", r.segment), f("leg", r.leg), f("segment_strain", r.segment_strain);
  f("steady", r.steady);
  sim::StressSample& s = r.stress;
  f("strain", s.strain), f("time", s.time), f("shear_rate", s.shear_rate);
  tensor_fields("by_type_hydrodynamic", s.by_type.hydrodynamic, f);
  tensor_fields("by_type_contact", s.by_type.contact, f);
  tensor_fields("by_type_repulsion", s.by_type.repulsion, f);
  tensor_fields("by_source_hydrodynamic", s.by_source.hydrodynamic, f);
  tensor_fields("by_source_contact", s.by_source.contact, f);
  tensor_fields("by_source_repulsion", s.by_source.repulsion, f);
  tensor_fields("total", s.total, f);
  f("eta_r", s.eta_r), f("eta_hydro", s.eta_hydro), f("eta_contact", s.eta_contact);
  f("eta_repulsion", s.eta_repulsion), f("eta_hydro_source", s.eta_hydro_source);
  f("eta_contact_source", s.eta_contact_source);
  f("eta_repulsion_source", s.eta_repulsion_source);
  f("eta_contact_dashpot", s.eta_contact_dashpot), f("stress_reduced", s.stress_reduced);
  f("n1", s.n1), f("n2", s.n2), f("particle_pressure", s.particle_pressure);
  f("contact_number", s.contact_number);
  f("frictional_contact_number", s.frictional_contact_number);
  f("max_overlap", s.max_overlap), f("mean_overlap", s.mean_overlap);
  f("power_input", s.power_input), f("dissipation", s.dissipation);
  f("elastic_power", s.elastic_power);
}

void steady_fields(sim::SteadyStateResult& s, auto&& f) {
  static_assert(sizeof(sim::SteadyStateResult) == 22 * sizeof(double),
                "a field was added to sim::SteadyStateResult: add it to steady_fields");
  f("shear_rate", s.shear_rate), f("stress_reduced", s.stress_reduced), f("eta_r", s.eta_r);
  f("eta_r_stderr", s.eta_r_stderr), f("eta_hydro", s.eta_hydro);
  f("eta_contact", s.eta_contact), f("eta_repulsion", s.eta_repulsion);
  f("eta_hydro_stderr", s.eta_hydro_stderr), f("eta_contact_stderr", s.eta_contact_stderr);
  f("eta_hydro_source", s.eta_hydro_source), f("eta_contact_source", s.eta_contact_source);
  f("eta_repulsion_source", s.eta_repulsion_source), f("n1", s.n1), f("n2", s.n2);
  f("particle_pressure", s.particle_pressure), f("contact_number", s.contact_number);
  f("frictional_contact_number", s.frictional_contact_number);
  f("max_overlap", s.max_overlap), f("mean_overlap", s.mean_overlap);
  f("eta_contact_dashpot", s.eta_contact_dashpot), f("kn", s.kn), f("samples", s.samples);
}

void diagnostics_fields(sim::SimulationDiagnostics& d, auto&& f) {
  static_assert(sizeof(sim::SimulationDiagnostics) == 15 * 8,
                "a field was added to sim::SimulationDiagnostics: add it to diagnostics_fields");
  f("steps", d.steps), f("list_rebuilds", d.list_rebuilds);
  f("factorizations", d.factorizations), f("pcg_solves", d.pcg_solves);
  f("pcg_iterations", d.pcg_iterations), f("pcg_fallbacks", d.pcg_fallbacks);
  f("max_overlap", d.max_overlap), f("min_dt", d.min_dt), f("max_dt", d.max_dt);
  f("seconds_neighbors", d.seconds_neighbors), f("seconds_assembly", d.seconds_assembly);
  f("seconds_factorize", d.seconds_factorize), f("seconds_solve", d.seconds_solve);
  f("seconds_forces", d.seconds_forces), f("seconds_stress", d.seconds_stress);
}

/// A float64 channel value as the field's type; false when it does not fit (non-integral,
/// out of range, not finite where a count is meant).
template <class T>
bool from_double(double v, T& out) {
  if constexpr (std::is_same_v<T, bool>) {
    if (v != 0.0 && v != 1.0) return false;
    out = v != 0.0;
  } else if constexpr (std::is_integral_v<T>) {
    const double lo = std::is_signed_v<T> ? -2.0e9 : 0.0;
    const double hi = std::is_same_v<T, int> ? 2.0e9 : 9.0e15;
    if (!(v >= lo && v <= hi) || v != std::floor(v)) return false;
    out = static_cast<T>(v);
  } else {
    out = v;
  }
  return true;
}

/// A block with one channel per field of `rows` (in field-list order).
template <class Row, class Fields>
Block to_block(const std::string& name, std::vector<Row> rows, Fields fields) {
  Block b;
  b.name = name;
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  Row probe{};
  fields(probe, [&](const char* field, auto&) {
    names.emplace_back(field);
    columns.emplace_back();
  });
  for (Row& row : rows) {
    std::size_t k = 0;
    fields(row, [&](const char*, auto& v) { columns[k++].push_back(static_cast<double>(v)); });
  }
  for (std::size_t k = 0; k < names.size(); ++k) {
    b.channels.push_back(make_channel(names[k], std::move(columns[k])));
  }
  return b;
}

template <class Row, class Fields>
Expected<std::vector<Row>> from_block(const Dataset& d, const std::string& name,
                                      const std::string& file, Fields fields) {
  const Block* block = nullptr;
  for (const auto& b : d.blocks) {
    if (b.name == name) block = &b;
  }
  if (block == nullptr) {
    return make_error(ErrorCode::kCorrupt, "{}: checkpoint block '{}' is missing", file, name);
  }
  std::vector<const std::vector<double>*> columns;
  Status status = Status::ok();
  Row probe{};
  fields(probe, [&](const char* field, auto&) {
    if (!status) return;
    const Channel* ch = block->find_channel(field);
    if (ch == nullptr || !ch->decoded) {
      status = make_error(ErrorCode::kCorrupt, "{}: checkpoint block '{}' has no channel '{}'",
                          file, name, field);
      return;
    }
    if (!columns.empty() && ch->samples.size() != columns.front()->size()) {
      status = make_error(ErrorCode::kCorrupt,
                          "{}: checkpoint block '{}': channel '{}' has {} rows, expected {}", file,
                          name, field, ch->samples.size(), columns.front()->size());
      return;
    }
    columns.push_back(&ch->samples);
  });
  SHEARREV_RETURN_IF_ERROR(status);
  const std::size_t n = columns.empty() ? 0 : columns.front()->size();
  std::vector<Row> rows(n);
  for (std::size_t i = 0; i < n && status; ++i) {
    std::size_t k = 0;
    fields(rows[i], [&](const char* field, auto& v) {
      const double x = (*columns[k++])[i];
      if (status && !from_double(x, v)) {
        status = make_error(ErrorCode::kCorrupt,
                            "{}: checkpoint block '{}' row {}: '{}' = {} is not a valid value",
                            file, name, i, field, x);
      }
    });
  }
  SHEARREV_RETURN_IF_ERROR(status);
  return rows;
}

constexpr const char* kProgress = "checkpoint_";

}  // namespace

Dataset state_to_dataset(const sim::SimulationState& state) {
  Dataset d;
  d.format = "hdf5";
  d.properties.set("schema", kSimStateSchema);
  add_state(d, state, "");
  return d;
}

Expected<sim::SimulationState> state_from_dataset(const Dataset& d, const std::string& file) {
  if (d.properties.get("schema") != std::optional<std::string>(kSimStateSchema)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: not a simulation state (property schema != \"{}\")", file,
                      kSimStateSchema);
  }
  return read_state(d, file, "");
}

bool is_checkpoint(const Dataset& d) {
  return d.properties.get("checkpoint") == std::optional<std::string>(kSimCheckpointSchema);
}

Dataset checkpoint_to_dataset(const SimCheckpoint& c) {
  const sim::ProtocolCheckpoint& p = c.progress;
  Dataset d = state_to_dataset(p.state);
  d.properties.set("checkpoint", kSimCheckpointSchema);
  auto set = [&](const char* key, std::string value) {
    d.properties.set(std::string(kProgress) + key, std::move(value));
  };
  set("config", c.config_json);
  set("complete", p.complete ? "1" : "0");
  set("fraction", exact(p.fraction()));
  set("segment", std::to_string(p.segment));
  set("segment_strain", exact(p.segment_strain));
  set("next_output", std::to_string(p.next_output));
  set("overlap_average", exact(p.overlap_average));
  set("last_adjusted", exact(p.last_adjusted));
  set("strain_travelled", exact(p.strain_travelled));
  set("planned_strain", exact(p.planned_strain));
  set("wall_seconds", exact(p.wall_seconds));
  set("cpu_seconds", exact(p.cpu_seconds));
  set("normal_stiffness", exact(p.normal_stiffness));
  set("warnings", json(p.warnings).dump());
  set("preamble_warnings", json(c.preamble_warnings).dump());
  sim::SimulationDiagnostics diag = p.diagnostics;
  diagnostics_fields(diag, [&](const char* name, auto& v) {
    set((std::string("diag_") + name).c_str(), fmt::format("{}", v));  // exact for both types
  });
  d.blocks.push_back(
      to_block("samples", p.samples, [](sim::RunSample& r, auto&& f) { sample_fields(r, f); }));
  d.blocks.push_back(to_block("steady", p.steady,
                              [](sim::SteadyStateResult& r, auto&& f) { steady_fields(r, f); }));
  add_state(d, c.initial, "initial_");
  return d;
}

Expected<SimCheckpoint> checkpoint_from_dataset(const Dataset& d, const std::string& file) {
  if (!is_checkpoint(d)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: not a checkpoint (property checkpoint != \"{}\")", file,
                      kSimCheckpointSchema);
  }
  SimCheckpoint c;
  sim::ProtocolCheckpoint& p = c.progress;
  SHEARREV_ASSIGN_OR_RETURN(p.state, state_from_dataset(d, file));
  SHEARREV_ASSIGN_OR_RETURN(c.initial, read_state(d, file, "initial_"));
  auto text = [&](const char* key) -> Expected<std::string> {
    auto v = d.properties.get(std::string(kProgress) + key);
    if (!v) {
      return make_error(ErrorCode::kCorrupt, "{}: checkpoint property '{}{}' is missing", file,
                        kProgress, key);
    }
    return *v;
  };
  auto number = [&](const char* key, auto& out) -> Status {
    SHEARREV_ASSIGN_OR_RETURN(const std::string t, text(key));
    auto v = d.properties.get_number(std::string(kProgress) + key);
    if (!v || !from_double(*v, out) || !std::isfinite(*v)) {
      return make_error(ErrorCode::kCorrupt, "{}: checkpoint property '{}{}' = \"{}\" is not valid",
                        file, kProgress, key, printable_name(t));
    }
    return Status::ok();
  };
  auto strings = [&](const char* key, std::vector<std::string>& out) -> Status {
    SHEARREV_ASSIGN_OR_RETURN(const std::string t, text(key));
    const json j = json::parse(t, nullptr, false);
    if (!j.is_array()) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: checkpoint property '{}{}' is not a JSON array of strings", file,
                        kProgress, key);
    }
    for (const auto& e : j) {
      if (!e.is_string()) {
        return make_error(ErrorCode::kCorrupt,
                          "{}: checkpoint property '{}{}' is not a JSON array of strings", file,
                          kProgress, key);
      }
      out.push_back(e.get<std::string>());
    }
    return Status::ok();
  };
  SHEARREV_ASSIGN_OR_RETURN(c.config_json, text("config"));
  SHEARREV_RETURN_IF_ERROR(number("complete", p.complete));
  SHEARREV_RETURN_IF_ERROR(number("segment", p.segment));
  SHEARREV_RETURN_IF_ERROR(number("segment_strain", p.segment_strain));
  SHEARREV_RETURN_IF_ERROR(number("next_output", p.next_output));
  SHEARREV_RETURN_IF_ERROR(number("overlap_average", p.overlap_average));
  SHEARREV_RETURN_IF_ERROR(number("last_adjusted", p.last_adjusted));
  SHEARREV_RETURN_IF_ERROR(number("strain_travelled", p.strain_travelled));
  SHEARREV_RETURN_IF_ERROR(number("planned_strain", p.planned_strain));
  SHEARREV_RETURN_IF_ERROR(number("wall_seconds", p.wall_seconds));
  SHEARREV_RETURN_IF_ERROR(number("cpu_seconds", p.cpu_seconds));
  SHEARREV_RETURN_IF_ERROR(number("normal_stiffness", p.normal_stiffness));
  SHEARREV_RETURN_IF_ERROR(strings("warnings", p.warnings));
  SHEARREV_RETURN_IF_ERROR(strings("preamble_warnings", c.preamble_warnings));
  Status status = Status::ok();
  diagnostics_fields(p.diagnostics, [&](const char* name, auto& v) {
    if (status) status = number((std::string("diag_") + name).c_str(), v);
  });
  SHEARREV_RETURN_IF_ERROR(status);
  if (p.segment < 0 || !(p.segment_strain >= 0.0) || !(p.planned_strain > 0.0) ||
      !(p.normal_stiffness > 0.0)) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: checkpoint progress is inconsistent (segment {}, segment strain {}, "
                      "planned strain {}, kn {})",
                      file, p.segment, p.segment_strain, p.planned_strain, p.normal_stiffness);
  }
  SHEARREV_ASSIGN_OR_RETURN(
      p.samples, from_block<sim::RunSample>(
                     d, "samples", file, [](sim::RunSample& r, auto&& f) { sample_fields(r, f); }));
  SHEARREV_ASSIGN_OR_RETURN(
      p.steady,
      from_block<sim::SteadyStateResult>(
          d, "steady", file, [](sim::SteadyStateResult& r, auto&& f) { steady_fields(r, f); }));
  if (p.state.size() != c.initial.size()) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: checkpoint holds {} particles but its initial configuration {}", file,
                      p.state.size(), c.initial.size());
  }
  return c;
}

}  // namespace shearrev::results
