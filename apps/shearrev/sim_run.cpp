// One simulation run into a directory (see sim_run.hpp); shared by `simulate` and `sweep`.
#include "apps/shearrev/sim_run.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "apps/shearrev/reversal_pipeline.hpp"
#include "calibration/calibrate.hpp"
#include "calibration/calibrated_trace.hpp"
#include "calibration/profile_toml.hpp"
#include "core/atomic_file.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "reversal/analysis.hpp"
#include "sim/units.hpp"

namespace shearrev::app {
namespace fs = std::filesystem;
using nlohmann::json;

// --- simulation state <-> Dataset (HDF5 through lib/io) ------------------------------------
namespace {
constexpr const char* kStateSchema = "shearrev.sim_state.v1";

}  // namespace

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
  // The corrector's reused factor (CorrectorSolve::kPcgReuse): saved so a restart rebuilds the
  // same (stale) factor and continues bit for bit.
  d.properties.set("factor_strain", exact(s.factor_strain));
  d.properties.set("last_pcg_iterations", std::to_string(s.last_pcg_iterations));
  // Implicit tangential springs: the last step (the next one's guess follows it) and the held
  // factor's kt dt; its sticking contacts are the block "factor_sticking".
  d.properties.set("last_dt", exact(s.last_dt));
  d.properties.set("factor_kt_dt", exact(s.factor_kt_dt));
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
  if (s.factor_positions.size() == n) {
    particles.channels.push_back(make_channel("factor_x", column(s.factor_positions, 0), "a"));
    particles.channels.push_back(make_channel("factor_y", column(s.factor_positions, 1), "a"));
    particles.channels.push_back(make_channel("factor_z", column(s.factor_positions, 2), "a"));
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
  Block sticking;
  sticking.name = "factor_sticking";
  std::vector<double> sf, ss;
  for (const auto& [i, j] : s.factor_sticking) {
    sf.push_back(i);
    ss.push_back(j);
  }
  sticking.channels.push_back(make_channel("first", std::move(sf)));
  sticking.channels.push_back(make_channel("second", std::move(ss)));
  d.blocks.push_back(std::move(sticking));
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
  const Block* sticking = nullptr;
  for (const auto& b : d.blocks) {
    if (b.name == "particles") particles = &b;
    if (b.name == "contacts") contacts = &b;
    if (b.name == "factor_sticking") sticking = &b;
  }
  // Written since issue 13 (implicit springs); older restart files lack them: 0 = no guess.
  if (d.properties.get_number("last_dt")) {
    SHEARREV_ASSIGN_OR_RETURN(s.last_dt, prop("last_dt"));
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
    s.last_pcg_iterations = static_cast<int>(pcg);
    if (d.properties.get_number("factor_kt_dt")) {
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

namespace {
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
      "mean_overlap,power_input,dissipation,elastic_power,eta_contact_dashpot\n";
  for (const auto& row : r.samples) {
    const auto& s = row.stress;
    out += fmt::format(
        "{},{},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},"
        "{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.6g},{:.6g},{:.6g},{:.6g},{:.10g},{:.10g},"
        "{:.10g},{:.10g}\n",
        row.segment, row.leg, row.segment_strain, s.strain, s.time, s.shear_rate, s.eta_r,
        s.eta_hydro, s.eta_contact, s.eta_repulsion, s.eta_hydro_source, s.eta_contact_source,
        s.eta_repulsion_source, s.stress_reduced, s.n1, s.n2, s.particle_pressure, s.contact_number,
        s.frictional_contact_number, s.max_overlap, s.mean_overlap, s.power_input, s.dissipation,
        s.elastic_power, s.eta_contact_dashpot);
  }
  return out;
}

std::string flowcurve_csv(const sim::RunResult& r) {
  std::string out =
      "shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,eta_contact,"
      "eta_repulsion,eta_hydro_stderr,eta_contact_stderr,eta_contact_dashpot\n";
  for (const auto& s : r.steady) {
    out += fmt::format(
        "{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g}\n",
        s.shear_rate, s.stress_reduced, s.eta_r, s.eta_r_stderr, s.eta_hydro, s.eta_contact,
        s.eta_repulsion, s.eta_hydro_stderr, s.eta_contact_stderr, s.eta_contact_dashpot);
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
          {"eta_hydro_stderr", number(s.eta_hydro_stderr)},
          {"eta_contact_stderr", number(s.eta_contact_stderr)},
          {"eta_contact_dashpot", s.eta_contact_dashpot},
          {"kn", s.kn},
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
          {"eta_contact_before_stderr", c.contact_before_stderr},
          {"eta_r_before", c.total_before},
          {"eta_r_before_stderr", c.total_before_stderr}};
}

/// The read-off of lib/reversal on the virtual DAQ trace, through the same calibration step
/// (motion window, strain zero) as `shearrev reversal` on a direct-channel file.
Expected<reversal::ReversalResult> readoff(const Dataset& daq, const SimulationConfig& c) {
  SHEARREV_ASSIGN_OR_RETURN(
      const calibration::InstrumentProfile profile,
      calibration::parse_profile(kDirectProfileToml, "built-in direct stress/strain profile"));
  SHEARREV_ASSIGN_OR_RETURN(
      const calibration::CalibratedTrace trace,
      calibration::calibrate_block(daq.blocks.front(), profile, "virtual_daq.csv"));
  reversal::ReversalOptions o;
  o.eta0_Pa_s = c.si.solvent_viscosity_pa_s;
  o.nominal_rate_1_per_s = c.protocol.shear_rate * c.si.rate_unit_per_s();
  o.lag_mask_time_constants = 0.0;
  // A simulation has no instrument offset: a per-cycle offset estimated from its fluctuating
  // steady legs would only add their noise to eta_H.
  o.remove_stress_offset = false;
  // The local-rate fit keeps the read-off's defaults (its widening rule finds the width the
  // sparse regular outputs need), as `shearrev reversal` of virtual_daq.csv does. (The fixed
  // 2.5 output spacings used before issue 11 gave the same eta_H at N = 60 and moved eta_inf by
  // 3e-5 relative.)
  // The simulation's outputs are exact (no noise): the steady window is the same last 10 %.
  o.steady_fraction = 0.1;
  return reversal::analyze_reversals(trace, o);
}
}  // namespace

Expected<SimRunOutput> run_simulation(const SimulationConfig& c, const SimRunProvenance& prov,
                                      const fs::path& out, const sim::ProgressCallback& progress) {
  std::optional<sim::SimulationState> initial;
  sim::PackingDiagnostics packing{.relaxed = true};
  if (!c.restart.empty()) {
    SHEARREV_ASSIGN_OR_RETURN(const Dataset ds, io::read_hdf5(c.restart));
    SHEARREV_ASSIGN_OR_RETURN(sim::SimulationState st, state_from_dataset(ds, c.restart));
    initial = std::move(st);
  } else {
    SHEARREV_ASSIGN_OR_RETURN(sim::SimulationState st,
                              sim::make_random_packing(c.params, &packing));
    initial = std::move(st);
  }
  const Dataset initial_dataset = state_to_dataset(*initial);
  if (!out.empty()) SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(out));

  SHEARREV_ASSIGN_OR_RETURN(sim::RunResult r,
                            sim::run_protocol(c.params, c.protocol, std::move(initial), progress));
  // The packing was made here, not in run_protocol: its warning is added here.
  if (!packing.relaxed)
    r.warnings.insert(r.warnings.begin(), sim::packing_warning(c.params, packing));
  SimRunOutput output;
  output.warnings = r.warnings;

  const Dataset daq = virtual_daq_dataset(r, c.si);
  json summary;
  summary["schema"] = "shearrev.simulation.v1";
  summary["steady"] = json::array();
  for (const auto& s : r.steady) summary["steady"].push_back(steady_json(s));
  if (r.reversal.has_value()) {
    json rev;
    json direct = components_json(r.reversal->by_type);
    direct["eta_contact_dashpot_before"] = r.reversal->by_type.contact_dashpot_before;
    direct["eta_contact_dashpot_after"] = r.reversal->by_type.contact_dashpot_after;
    direct["by_source"] = components_json(r.reversal->by_source);
    direct["by_type_all_lubrication"] = components_json(r.reversal->by_type_all_lubrication);
    json as_contact = components_json(r.reversal->by_type_dashpots_as_contact);
    as_contact["eta_contact_dashpot_before"] =
        r.reversal->by_type_dashpots_as_contact.contact_dashpot_before;
    as_contact["eta_contact_dashpot_after"] =
        r.reversal->by_type_dashpots_as_contact.contact_dashpot_after;
    direct["by_type_dashpots_as_contact"] = as_contact;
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
      const auto& dd = r.reversal->by_type_dashpots_as_contact;
      output.report_lines.push_back(fmt::format(
          "reversal read-off (lib/reversal on virtual_daq.csv): eta_H = {:.4g} +- {:.2g}, "
          "eta_inf = {:.4g} +- {:.2g}, eta_C = {:.4g} +- {:.2g}",
          s.eta_H, s.eta_H_stderr, s.eta_inf, s.eta_inf_stderr, s.eta_C, s.eta_C_stderr));
      output.report_lines.push_back(fmt::format(
          "direct split by force type (hydrodynamic = all lubrication, touching pairs' dashpots "
          "included; contact = springs): hydro after = {:.4g} +- {:.2g}, contact before = "
          "{:.4g} +- {:.2g}, eta_r before = {:.4g} +- {:.2g} (hydro before {:.4g}, contact "
          "after {:.4g}; dashpots before {:.4g}, after {:.4g})",
          d.hydro_after, d.hydro_after_stderr, d.contact_before, d.contact_before_stderr,
          d.total_before, d.total_before_stderr, d.hydro_before, d.contact_after,
          d.contact_dashpot_before, d.contact_dashpot_after));
      output.report_lines.push_back(fmt::format(
          "direct split by type, dashpots as contact: hydro after = {:.4g}, contact before = "
          "{:.4g}",
          dd.hydro_after, dd.contact_before));
      output.report_lines.push_back(
          fmt::format("direct split by source: hydro after = {:.4g}, contact before = {:.4g} "
                      "(hydro before {:.4g}, contact after {:.4g})",
                      ds.hydro_after, ds.contact_before, ds.hydro_before, ds.contact_after));
      output.report_lines.push_back(fmt::format(
          "read-off / direct (by type): eta_H / hydro after = {:.3f}, eta_C / contact before = "
          "{:.3f}, eta_inf / eta_r before = {:.3f}",
          s.eta_H / d.hydro_after, s.eta_C / d.contact_before, s.eta_inf / d.total_before));
    } else {
      rev["readoff"] = nullptr;
      rev["readoff_error"] = ro.error().message;
      output.warnings.push_back("reversal read-off failed: " + ro.error().message);
    }
    summary["reversal"] = rev;
  }
  const int threads = c.params.threads;
  summary["run"] = {{"wall_s", r.wall_seconds},
                    {"cpu_s", r.cpu_seconds},
                    {"steps", r.diagnostics.steps},
                    {"strain", r.strain_travelled},
                    {"n_particles", c.params.n_particles},
                    {"threads", threads},
                    // kn at the end of the run: the configured one, or with overlap_target the
                    // one the pre-shear adjusted it to (provenance.options.kn is the start)
                    {"kn", r.normal_stiffness},
                    {"list_rebuilds", r.diagnostics.list_rebuilds},
                    {"factorizations", r.diagnostics.factorizations},
                    {"min_strain_step", r.diagnostics.min_dt},
                    {"max_strain_step", r.diagnostics.max_dt},
                    {"max_overlap", r.diagnostics.max_overlap},
                    {"pcg_solves", r.diagnostics.pcg_solves},
                    {"pcg_iterations", r.diagnostics.pcg_iterations},
                    {"pcg_fallbacks", r.diagnostics.pcg_fallbacks},
                    // process CPU seconds per phase of the step
                    {"cpu_seconds",
                     {{"neighbors", r.diagnostics.seconds_neighbors},
                      {"assembly", r.diagnostics.seconds_assembly},
                      {"factorize", r.diagnostics.seconds_factorize},
                      {"solve", r.diagnostics.seconds_solve},
                      {"forces", r.diagnostics.seconds_forces},
                      {"stress", r.diagnostics.seconds_stress}}}};
  summary["virtual_daq"] = {{"path", "virtual_daq.csv"},
                            {"eta0_Pa_s", c.si.solvent_viscosity_pa_s},
                            {"radius_m", c.si.radius_m},
                            {"critical_load_N", c.si.force_n},
                            {"rate_unit_per_s", c.si.rate_unit_per_s()},
                            {"stress_unit_Pa", c.si.stress_unit_pa()}};
  summary["warnings"] = r.warnings;
  summary["provenance"] = {{"tool", std::string("shearrev ") + kVersion},
                           {"config", prov.config_path},
                           {"config_sha256", prov.config_sha256},
                           {"overrides", prov.overrides},
                           {"restart", c.restart},
                           {"seed", c.params.seed},
                           {"options", c.effective},
                           {"ordering_used", sim::to_string(sim::effective_ordering(
                                                 c.params.ordering, c.params.n_particles))},
                           {"units",
                            "lib/sim/units.hpp: length a, force F_CL, rate "
                            "F_CL/(6 pi eta0 a^2)"}};

  output.virtual_daq = daq;
  if (out.empty()) {  // in memory only
    output.summary = std::move(summary);
    output.result = std::move(r);
    return output;
  }
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "summary.json", summary.dump(2) + "\n"));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "samples.csv", samples_csv(r)));
  if (c.protocol.protocol == sim::Protocol::kSweep) {
    SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "flowcurve.csv", flowcurve_csv(r)));
  }
  io::DelimitedWriteOptions dw;
  dw.write_time_column = false;
  // 17 digits: the file holds the trace the simulator's own read-off used, bit for bit. At 12
  // digits the read-off of the file moved eta_H by 2.2 % at N = 60 (rounding the leg ends'
  // strains, e.g. 2.4999999999995546 to 2.5, moves samples across the reversal instants).
  dw.significant_digits = 17;
  SHEARREV_RETURN_IF_ERROR(write_via_temporary(out / "virtual_daq.csv", [&](const fs::path& tmp) {
    return io::write_delimited(daq, tmp, dw);
  }));
  const Dataset final_dataset = state_to_dataset(r.final_state);
  for (const auto& [name, ds] :
       {std::pair{"initial.h5", &initial_dataset}, std::pair{"restart.h5", &final_dataset}}) {
    const Dataset* data = ds;  // clang 14 cannot capture a structured binding
    SHEARREV_RETURN_IF_ERROR(write_via_temporary(
        out / name, [&](const fs::path& tmp) { return io::write_hdf5(*data, tmp); }));
  }
  output.summary = std::move(summary);
  output.result = std::move(r);
  return output;
}

}  // namespace shearrev::app
