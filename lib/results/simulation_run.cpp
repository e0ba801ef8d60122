#include "results/simulation_run.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>
#include <type_traits>

#include "core/dataset.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
namespace {

using detail::read_object;
using detail::Reader;
using detail::write_object;
using nlohmann::json;

// Every struct's keys, once: `f(path, field)` with a dotted path into the object. The writer
// and the reader below both walk these lists.
template <class S, class F>
void steady_keys(S& s, F&& f) {
  f("shear_rate", s.shear_rate), f("stress_reduced", s.stress_reduced), f("eta_r", s.eta_r);
  f("eta_r_stderr", s.eta_r_stderr), f("eta_hydro", s.eta_hydro);
  f("eta_contact", s.eta_contact), f("eta_repulsion", s.eta_repulsion);
  f("eta_hydro_stderr", s.eta_hydro_stderr), f("eta_contact_stderr", s.eta_contact_stderr);
  f("eta_contact_dashpot", s.eta_contact_dashpot), f("kn", s.kn);
  f("by_source.eta_hydro", s.eta_hydro_source), f("by_source.eta_contact", s.eta_contact_source);
  f("by_source.eta_repulsion", s.eta_repulsion_source);
  f("n1", s.n1), f("n2", s.n2), f("particle_pressure", s.particle_pressure);
  f("contact_number", s.contact_number);
  f("frictional_contact_number", s.frictional_contact_number);
  f("max_overlap", s.max_overlap), f("mean_overlap", s.mean_overlap), f("samples", s.samples);
}

// `with_dashpot`: the by-type groupings also state the dashpots' part.
template <class C, class F>
void component_keys(C& c, bool with_dashpot, F&& f) {
  f("eta_hydro_before", c.hydro_before), f("eta_contact_before", c.contact_before);
  f("eta_repulsion_before", c.repulsion_before), f("eta_hydro_after", c.hydro_after);
  f("eta_contact_after", c.contact_after), f("eta_repulsion_after", c.repulsion_after);
  f("eta_hydro_after_stderr", c.hydro_after_stderr);
  f("eta_contact_before_stderr", c.contact_before_stderr);
  f("eta_r_before", c.total_before), f("eta_r_before_stderr", c.total_before_stderr);
  if (with_dashpot) {
    f("eta_contact_dashpot_before", c.contact_dashpot_before);
    f("eta_contact_dashpot_after", c.contact_dashpot_after);
  }
}

template <class R, class F>
void readoff_keys(R& r, F&& f) {
  f("eta_H", r.eta_H), f("eta_H_stderr", r.eta_H_stderr), f("eta_inf", r.eta_inf);
  f("eta_inf_stderr", r.eta_inf_stderr), f("eta_C", r.eta_C), f("eta_C_stderr", r.eta_C_stderr);
  f("n_reversals", r.n_reversals), f("warnings", r.warnings);
}

template <class R, class F>
void run_keys(R& r, F&& f) {
  auto& d = r.diagnostics;
  f("wall_s", r.wall_s), f("cpu_s", r.cpu_s), f("steps", d.steps), f("strain", r.strain);
  f("n_particles", r.n_particles), f("threads", r.threads), f("kn", r.kn);
  f("list_rebuilds", d.list_rebuilds), f("factorizations", d.factorizations);
  f("min_strain_step", d.min_dt), f("max_strain_step", d.max_dt);
  f("max_overlap", d.max_overlap), f("pcg_solves", d.pcg_solves);
  f("pcg_iterations", d.pcg_iterations), f("pcg_fallbacks", d.pcg_fallbacks);
  f("cpu_seconds.neighbors", d.seconds_neighbors), f("cpu_seconds.assembly", d.seconds_assembly);
  f("cpu_seconds.factorize", d.seconds_factorize), f("cpu_seconds.solve", d.seconds_solve);
  f("cpu_seconds.forces", d.seconds_forces), f("cpu_seconds.stress", d.seconds_stress);
  f("checkpoint_interval_s", r.checkpoint_interval_s), f("checkpoints", r.checkpoints);
  f("checkpoint_s", r.checkpoint_s), f("resumed", r.resumed);
  f("resumed_from_fraction", r.resumed_from_fraction);
}

template <class V, class F>
void virtual_daq_keys(V& v, F&& f) {
  f("path", v.path), f("eta0_Pa_s", v.eta0_Pa_s), f("radius_m", v.radius_m);
  f("critical_load_N", v.critical_load_N), f("rate_unit_per_s", v.rate_unit_per_s);
  f("stress_unit_Pa", v.stress_unit_Pa);
}

template <class P, class F>
void provenance_keys(P& p, F&& f) {
  f("tool", p.tool), f("config", p.config), f("config_sha256", p.config_sha256);
  f("overrides", p.overrides), f("restart", p.restart), f("resumed_from", p.resumed_from);
  f("seed", p.seed), f("options", p.options), f("ordering_used", p.ordering_used);
  f("units", p.units);
}

// The direct parts' groupings: (key, member, with the dashpot keys).
template <class D, class F>
void direct_groupings(D& d, F&& f) {
  f("by_source", d.by_source, false);
  f("by_type_all_lubrication", d.by_type_all_lubrication, false);
  f("by_type_dashpots_as_contact", d.by_type_dashpots_as_contact, true);
}

}  // namespace

SimReadoff SimReadoff::of(const reversal::ReversalResult& r) {
  const reversal::ReversalSummary& s = r.summary;
  return SimReadoff{.eta_H = s.eta_H,
                    .eta_H_stderr = s.eta_H_stderr,
                    .eta_inf = s.eta_inf,
                    .eta_inf_stderr = s.eta_inf_stderr,
                    .eta_C = s.eta_C,
                    .eta_C_stderr = s.eta_C_stderr,
                    .n_reversals = s.n_reversals,
                    .warnings = r.warnings};
}

double SimulationSummary::shear_rate_reduced() const {
  const json& options = provenance.options;
  for (const json* o :
       {&options,
        options.is_object() && options.contains("protocol") ? &options["protocol"] : &options}) {
    if (!o->is_object()) continue;
    const auto it = o->find("shear_rate");
    if (it != o->end() && it->is_number()) return it->get<double>();
  }
  return std::numeric_limits<double>::quiet_NaN();
}

json simulation_provenance_json(const SimulationSummary& s) {
  json p = write_object(s.provenance, [](auto& x, auto&& f) { provenance_keys(x, f); });
  p["virtual_daq"] = write_object(s.virtual_daq, [](auto& x, auto&& f) { virtual_daq_keys(x, f); });
  return p;
}

json simulation_summary_json(const SimulationSummary& s) {
  json j;
  j["schema"] = kSimulationSchema;
  j["steady"] = json::array();
  for (const auto& st : s.steady) {
    j["steady"].push_back(write_object(st, [](auto& x, auto&& f) { steady_keys(x, f); }));
  }
  if (s.direct) {
    const sim::ReversalDirect& d = *s.direct;
    // The default grouping (by type, dashpots in the hydrodynamic part) at the top of "direct".
    json direct = write_object(d.by_type, [](auto& x, auto&& f) { component_keys(x, true, f); });
    direct_groupings(d, [&](const char* key, const sim::ReversalComponents& c, bool dashpot) {
      direct[key] =
          write_object(c, [dashpot](auto& x, auto&& f) { component_keys(x, dashpot, f); });
    });
    direct["reversals"] = d.reversals;
    json rev;
    rev["direct"] = std::move(direct);
    if (s.readoff) {
      rev["readoff"] = write_object(*s.readoff, [](auto& x, auto&& f) { readoff_keys(x, f); });
    } else {
      rev["readoff"] = nullptr;
      rev["readoff_error"] = s.readoff_error;
    }
    j["reversal"] = std::move(rev);
  }
  j["run"] = write_object(s.run, [](auto& x, auto&& f) { run_keys(x, f); });
  j["virtual_daq"] = write_object(s.virtual_daq, [](auto& x, auto&& f) { virtual_daq_keys(x, f); });
  j["warnings"] = s.warnings;
  j["provenance"] = write_object(s.provenance, [](auto& x, auto&& f) { provenance_keys(x, f); });
  return j;
}

Expected<SimulationSummary> parse_simulation_summary(const json& j, const std::string& file) {
  if (!j.is_object()) {
    return make_error(ErrorCode::kParse, "{}: not a JSON object; expected a simulation summary",
                      file);
  }
  const auto schema = j.find("schema");
  const std::string schema_text =
      schema != j.end() && schema->is_string() ? schema->get<std::string>() : std::string();
  if (schema_text != kSimulationSchema) {
    return make_error(ErrorCode::kParse, "{}: schema '{}'; expected '{}'", file,
                      printable_name(schema_text), kSimulationSchema);
  }
  SimulationSummary s;
  const auto steady = j.find("steady");
  if (steady != j.end() && !steady->is_array()) {
    return make_error(ErrorCode::kParse, "{}: \"steady\" is not an array", file);
  }
  for (std::size_t k = 0; steady != j.end() && k < steady->size(); ++k) {
    sim::SteadyStateResult st;
    SHEARREV_RETURN_IF_ERROR(read_object((*steady)[k], fmt::format("{}: steady[{}]", file, k), st,
                                         [](auto& x, auto&& f) { steady_keys(x, f); }));
    s.steady.push_back(st);
  }
  if (const auto rev = j.find("reversal"); rev != j.end() && rev->is_object()) {
    const auto direct = rev->find("direct");
    if (direct == rev->end()) {
      return make_error(ErrorCode::kParse, "{}: reversal has no \"direct\" parts", file);
    }
    sim::ReversalDirect d;
    SHEARREV_RETURN_IF_ERROR(read_object(*direct, file + ": reversal.direct", d.by_type,
                                         [](auto& x, auto&& f) { component_keys(x, true, f); }));
    Status status = Status::ok();
    direct_groupings(d, [&](const char* key, sim::ReversalComponents& c, bool dashpot) {
      const auto it = direct->find(key);
      if (!status || it == direct->end()) return;
      status = read_object(*it, fmt::format("{}: reversal.direct.{}", file, key), c,
                           [dashpot](auto& x, auto&& f) { component_keys(x, dashpot, f); });
    });
    SHEARREV_RETURN_IF_ERROR(status);
    if (!direct->contains("by_type_dashpots_as_contact")) {
      // Before issue 13 the top grouping counted the dashpots as contact.
      d.by_type_dashpots_as_contact = d.by_type;
      s.all_lubrication_known = direct->contains("by_type_all_lubrication");
      d.by_type = d.by_type_all_lubrication;
      // The dashpots' part is the same in both groupings (inside hydro or inside contact).
      d.by_type.contact_dashpot_before = d.by_type_dashpots_as_contact.contact_dashpot_before;
      d.by_type.contact_dashpot_after = d.by_type_dashpots_as_contact.contact_dashpot_after;
    }
    Reader count{*direct, file + ": reversal.direct", {}};
    count("reversals", d.reversals);
    if (!count.error.empty()) return make_error(ErrorCode::kParse, "{}", count.error);
    s.direct = d;
    const auto ro = rev->find("readoff");
    if (ro != rev->end() && ro->is_object()) {
      SimReadoff r;
      SHEARREV_RETURN_IF_ERROR(read_object(*ro, file + ": reversal.readoff", r,
                                           [](auto& x, auto&& f) { readoff_keys(x, f); }));
      s.readoff = std::move(r);
    } else {
      const auto why = rev->find("readoff_error");
      s.readoff_error = why != rev->end() && why->is_string() ? why->get<std::string>()
                                                              : std::string("no read-off");
    }
  }
  if (const auto it = j.find("run"); it != j.end()) {
    SHEARREV_RETURN_IF_ERROR(
        read_object(*it, file + ": run", s.run, [](auto& x, auto&& f) { run_keys(x, f); }));
  }
  if (const auto it = j.find("virtual_daq"); it != j.end()) {
    SHEARREV_RETURN_IF_ERROR(read_object(*it, file + ": virtual_daq", s.virtual_daq,
                                         [](auto& x, auto&& f) { virtual_daq_keys(x, f); }));
  }
  {
    Reader r{j, file, {}};
    r("warnings", s.warnings);
    if (!r.error.empty()) return make_error(ErrorCode::kParse, "{}", r.error);
  }
  if (const auto it = j.find("provenance"); it != j.end()) {
    SHEARREV_RETURN_IF_ERROR(read_object(*it, file + ": provenance", s.provenance,
                                         [](auto& x, auto&& f) { provenance_keys(x, f); }));
  }
  return s;
}

Expected<SimulationSummary> read_simulation_summary(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kNotFound, "{}: cannot open the simulation summary",
                      file.string());
  }
  std::stringstream text;
  text << in.rdbuf();
  const json j = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return make_error(ErrorCode::kParse, "{}: not valid JSON; expected a simulation summary",
                      file.string());
  }
  return parse_simulation_summary(j, file.string());
}

}  // namespace shearrev::results
