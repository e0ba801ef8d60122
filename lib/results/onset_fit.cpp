#include "results/onset_fit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "results/flow_tables.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
namespace {

using detail::read_object;
using detail::write_object;
using nlohmann::json;

constexpr const char* kEta0PropagatedInto =
    "fit_curve.csv eta_r_stderr, in quadrature with the point's own stderr (the eta0 part alone "
    "where that is unknown); not into the fit weights nor the Wyart-Cates parameter stderrs (a "
    "common factor of a state)";

template <class S, class F>
void state_keys(S& s, F&& f) {
  f("label", s.label), f("temperature_C", s.temperature_C), f("eta0_Pa_s", s.eta0_Pa_s);
  f("eta0_source", s.eta0_source), f("eta0_relative_stderr", s.eta0_relative_stderr);
  f("n_points", s.n_points), f("n_usable", s.n_usable);
}

template <class S, class F>
void eta0_uncertainty_keys(S& s, F&& f) {
  f("method", s.eta0_uncertainty_method), f("relative_stderr", s.eta0_relative_stderr);
}

template <class W, class F>
void wyart_cates_keys(W& w, F&& f) {
  f("rms_ln_residual", w.rms_ln_residual), f("n_points", w.n_points);
  f("n_flagged", w.n_flagged), f("starts_disagree", w.starts_disagree);
  f("warnings", w.warnings);
}

template <class W, class F>
void start_keys(W& w, F&& f) {
  f("sigma_star_start_Pa", w.sigma_star_start_Pa), f("sigma_star_Pa", w.sigma_star_Pa);
  f("cost", w.cost), f("converged", w.converged);
}

// onset_stress_Pa and its stderr are null when not found.
template <class O, class F>
void onset_keys(O& o, F&& f) {
  f("found", o.found), f("minimum_viscosity_stress_Pa", o.minimum_viscosity_stress_Pa);
  f("bootstrap_found_fraction", o.bootstrap_found_fraction), f("note", o.note);
}

// sigma0_Pa_stderr, critical_load_N and its stderr are null when not known.
template <class M, class F>
void simulation_keys(M& m, F&& f) {
  f("sigma0_Pa", m.sigma0_Pa), f("viscosity_factor", m.viscosity_factor);
  f("viscosity_factor_stderr", m.viscosity_factor_stderr), f("n_points_used", m.n_points_used);
  f("n_points_outside", m.n_points_outside), f("rms_ln_residual", m.rms_ln_residual);
  f("warnings", m.warnings);
}

json or_null(bool present, double v) { return present ? json_number(v) : json(nullptr); }

// A number of `j` at `key` that the writer writes as null when absent: true when present.
Expected<bool> optional_number(const json& j, const char* key, const std::string& where,
                               double& value) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return false;
  if (!it->is_number()) {
    return make_error(ErrorCode::kParse, "{}.{}: {}; expected a number or null", where, key,
                      printable_name(it->dump().substr(0, 60)));
  }
  value = it->get<double>();
  return true;
}

Status read_wyart_cates(const json& w, const std::string& at, OnsetState& st) {
  fit::WyartCatesFit& wc = st.wyart_cates;
  SHEARREV_RETURN_IF_ERROR(
      read_object(w, at, wc, [](auto& x, auto&& f) { wyart_cates_keys(x, f); }));
  std::string form;
  json phi;
  SHEARREV_RETURN_IF_ERROR(
      read_object(w, at, wc, [&](auto&, auto&& f) { f("form", form), f("volume_fraction", phi); }));
  bool known = form.empty();
  for (auto k : {flow::FrictionFraction::kExponential, flow::FrictionFraction::kStretched}) {
    if (form == flow::friction_fraction_name(k)) wc.params.form = k, known = true;
  }
  if (!known) {
    return make_error(ErrorCode::kParse, "{}.form: '{}'; expected exponential or stretched", at,
                      printable_name(form));
  }
  if (phi.is_number()) st.volume_fraction = phi.get<double>();
  if (const auto p = w.find("parameters"); p != w.end()) {
    SHEARREV_RETURN_IF_ERROR(detail::read_parameters(*p, at + ".parameters", wc.parameters));
  }
  if (const auto* ss = fit::find_parameter(wc.parameters, "sigma_star_Pa")) {
    wc.params.sigma_star_Pa = ss->value;
  }
  if (const auto s = w.find("solver"); s != w.end()) {
    SHEARREV_RETURN_IF_ERROR(detail::read_solver(*s, at + ".solver", wc.solver));
  }
  return detail::read_array(w, "starts", at + ".", [&](const json& e, const std::string& where) {
    return read_object(e, where, wc.starts.emplace_back(),
                       [](auto& x, auto&& f) { start_keys(x, f); });
  });
}

}  // namespace

void OnsetState::set_curve(const flow::RelativeViscosityCurve& curve) {
  label = curve.label;
  temperature_C = curve.temperature_C;
  eta0_Pa_s = curve.eta0_Pa_s;
  eta0_relative_stderr = curve.eta0_relative_stderr;
  n_points = curve.size();
  n_usable = curve.usable_count();
}

std::string onset_method_text(double slope_threshold) {
  return fmt::format("first upward crossing of d ln eta_r / d ln sigma = {}", slope_threshold);
}

json onset_state_json(const OnsetState& s) {
  json j = write_object(s, [](auto& x, auto&& f) { state_keys(x, f); });
  j["eta0_uncertainty"] = write_object(s, [](auto& x, auto&& f) { eta0_uncertainty_keys(x, f); });
  j["eta0_uncertainty"]["propagated_into"] = kEta0PropagatedInto;
  j["non_positive"] = detail::left_out_json(s.non_positive);
  const fit::WyartCatesFit& wc = s.wyart_cates;
  json w = write_object(wc, [](auto& x, auto&& f) { wyart_cates_keys(x, f); });
  w["form"] = std::string(flow::friction_fraction_name(wc.params.form));
  w["volume_fraction"] = s.volume_fraction ? json(*s.volume_fraction) : json(nullptr);
  w["parameters"] = detail::parameters_json(wc.parameters);
  w["solver"] = detail::solver_json(wc.solver, /*brief=*/false);
  w["starts"] = json::array();
  for (const auto& start : wc.starts) {
    w["starts"].push_back(write_object(start, [](auto& x, auto&& f) { start_keys(x, f); }));
  }
  j["wyart_cates"] = std::move(w);
  const fit::OnsetStress& o = s.onset;
  j["onset"] = write_object(o, [](auto& x, auto&& f) { onset_keys(x, f); });
  j["onset"]["method"] = s.onset_method;
  j["onset"]["onset_stress_Pa"] = or_null(o.found, o.onset_stress_Pa);
  j["onset"]["onset_stress_Pa_stderr"] = or_null(o.found, o.onset_stress_Pa_stderr);
  if (s.simulation) {
    const fit::SimulationMatch& m = *s.simulation;
    json sim = write_object(m, [](auto& x, auto&& f) { simulation_keys(x, f); });
    sim["sigma0_Pa_stderr"] = or_null(m.has_stderr, m.sigma0_Pa_stderr);
    sim["critical_load_N"] = or_null(m.has_critical_load, m.critical_load_N);
    sim["critical_load_N_stderr"] =
        or_null(m.has_critical_load && m.has_stderr, m.critical_load_N_stderr);
    sim["solver"] = detail::solver_json(m.solver, /*brief=*/false);
    j["simulation"] = std::move(sim);
  }
  return j;
}

json onset_summary_json(const OnsetSummary& s) {
  json states = json::array();
  for (const auto& st : s.states) states.push_back(onset_state_json(st));
  json j = {{"schema", kOnsetSchema}, {"states", std::move(states)}, {"warnings", s.warnings}};
  if (s.provenance) j["provenance"] = flow_provenance_json(*s.provenance);
  return j;
}

std::string onset_csv(const OnsetSummary& s) {
  const bool sim = !s.states.empty() && s.states.front().simulation.has_value();
  constexpr double kEmpty = std::numeric_limits<double>::quiet_NaN();
  std::vector<OnsetRow> rows;
  for (const auto& st : s.states) {
    const fit::FittedParameter* ss =
        fit::find_parameter(st.wyart_cates.parameters, "sigma_star_Pa");
    const fit::OnsetStress& o = st.onset;
    OnsetRow row{.temperature_C = st.temperature_C,
                 .sigma_star_Pa = ss ? ss->value : kEmpty,
                 .sigma_star_Pa_stderr = ss && ss->has_stderr ? ss->stderr_value : kEmpty,
                 .onset_stress_Pa = o.found ? o.onset_stress_Pa : kEmpty,
                 .onset_stress_Pa_stderr = o.found ? o.onset_stress_Pa_stderr : kEmpty};
    if (sim && st.simulation) {
      const fit::SimulationMatch& m = *st.simulation;
      row.sigma0_Pa = m.sigma0_Pa;
      row.sigma0_Pa_stderr = m.has_stderr ? m.sigma0_Pa_stderr : kEmpty;
      row.critical_load_N = m.has_critical_load ? m.critical_load_N : kEmpty;
      row.critical_load_N_stderr =
          m.has_critical_load && m.has_stderr ? m.critical_load_N_stderr : kEmpty;
    }
    rows.push_back(row);
  }
  return to_csv(rows, sim);
}

std::string onset_fit_curve_csv(const OnsetRun& run) {
  std::vector<OnsetFitRow> rows;
  for (std::size_t k = 0; k < run.curves.size() && k < run.summary.states.size(); ++k) {
    const auto& rel = run.curves[k];
    const OnsetState& st = run.summary.states[k];
    for (std::size_t i = 0; i < rel.size(); ++i) {
      const double sigma = rel.stress_Pa[i];
      const double model = st.wyart_cates.relative_viscosity_at(sigma, st.volume_fraction);
      const double residual = rel.usable(i) ? std::log(rel.relative_viscosity[i]) - std::log(model)
                                            : std::numeric_limits<double>::quiet_NaN();
      rows.push_back({.temperature_C = rel.temperature_C,
                      .stress_Pa = sigma,
                      .eta_r = rel.relative_viscosity[i],
                      .eta_r_stderr = rel.stderr_with_eta0(i),
                      .eta_r_model = model,
                      .residual = residual,
                      .flags = rel.flags[i]});
    }
  }
  return to_csv(rows);
}

std::string onset_model_curve_csv(const OnsetRun& run) {
  std::vector<OnsetModelRow> rows;
  for (std::size_t k = 0; k < run.curves.size() && k < run.summary.states.size(); ++k) {
    const auto& rel = run.curves[k];
    const OnsetState& st = run.summary.states[k];
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < rel.size(); ++i) {
      if (!rel.usable(i)) continue;
      lo = std::min(lo, rel.stress_Pa[i]);
      hi = std::max(hi, rel.stress_Pa[i]);
    }
    constexpr int kModelPoints = 100;
    for (int m = 0; m < kModelPoints && lo < hi; ++m) {
      const double sigma = lo * std::pow(hi / lo, static_cast<double>(m) / (kModelPoints - 1));
      rows.push_back(
          {.temperature_C = rel.temperature_C,
           .stress_Pa = sigma,
           .eta_r_model = st.wyart_cates.relative_viscosity_at(sigma, st.volume_fraction)});
    }
  }
  return to_csv(rows);
}

Status write_onset(const std::filesystem::path& dir, const OnsetRun& run) {
  return detail::write_files(dir,
                             {{kOnsetCsvFile, onset_csv(run.summary)},
                              {kFitCurveCsvFile, onset_fit_curve_csv(run)},
                              {kModelCurveCsvFile, onset_model_curve_csv(run)},
                              {"summary.json", onset_summary_json(run.summary).dump(2) + "\n"}});
}

Expected<OnsetSummary> parse_onset_summary(const json& j, const std::string& file) {
  SHEARREV_RETURN_IF_ERROR(detail::check_schema(j, file, kOnsetSchema, /*required=*/true));
  OnsetSummary s;
  SHEARREV_RETURN_IF_ERROR(
      read_object(j, file, s, [](auto& x, auto&& f) { f("warnings", x.warnings); }));
  const auto read_state = [&](const json& e, const std::string& at) -> Status {
    OnsetState st;
    SHEARREV_RETURN_IF_ERROR(read_object(e, at, st, [](auto& x, auto&& f) { state_keys(x, f); }));
    if (const auto u = e.find("eta0_uncertainty"); u != e.end()) {
      SHEARREV_RETURN_IF_ERROR(read_object(*u, at + ".eta0_uncertainty", st,
                                           [](auto& x, auto&& f) { eta0_uncertainty_keys(x, f); }));
    }
    if (const auto np = e.find("non_positive"); np != e.end()) {
      SHEARREV_RETURN_IF_ERROR(detail::read_left_out(*np, at + ".non_positive", st.non_positive));
    }
    if (const auto w = e.find("wyart_cates"); w != e.end()) {
      SHEARREV_RETURN_IF_ERROR(read_wyart_cates(*w, at + ".wyart_cates", st));
    }
    if (const auto o = e.find("onset"); o != e.end()) {
      const std::string where = at + ".onset";
      SHEARREV_RETURN_IF_ERROR(
          read_object(*o, where, st.onset, [](auto& x, auto&& f) { onset_keys(x, f); }));
      SHEARREV_RETURN_IF_ERROR(
          read_object(*o, where, st, [](auto& x, auto&& f) { f("method", x.onset_method); }));
      SHEARREV_RETURN_IF_ERROR(
          optional_number(*o, "onset_stress_Pa", where, st.onset.onset_stress_Pa));
      SHEARREV_RETURN_IF_ERROR(
          optional_number(*o, "onset_stress_Pa_stderr", where, st.onset.onset_stress_Pa_stderr));
    }
    if (const auto m = e.find("simulation"); m != e.end() && !m->is_null()) {
      const std::string where = at + ".simulation";
      fit::SimulationMatch sim;
      SHEARREV_RETURN_IF_ERROR(
          read_object(*m, where, sim, [](auto& x, auto&& f) { simulation_keys(x, f); }));
      SHEARREV_ASSIGN_OR_RETURN(
          sim.has_stderr, optional_number(*m, "sigma0_Pa_stderr", where, sim.sigma0_Pa_stderr));
      SHEARREV_ASSIGN_OR_RETURN(sim.has_critical_load,
                                optional_number(*m, "critical_load_N", where, sim.critical_load_N));
      SHEARREV_RETURN_IF_ERROR(
          optional_number(*m, "critical_load_N_stderr", where, sim.critical_load_N_stderr));
      if (const auto solver = m->find("solver"); solver != m->end()) {
        SHEARREV_RETURN_IF_ERROR(detail::read_solver(*solver, where + ".solver", sim.solver));
      }
      st.simulation = std::move(sim);
    }
    s.states.push_back(std::move(st));
    return Status::ok();
  };
  SHEARREV_RETURN_IF_ERROR(detail::read_array(j, "states", file + ": ", read_state));
  SHEARREV_RETURN_IF_ERROR(detail::read_provenance(j, file, s.provenance));
  return s;
}

Expected<OnsetSummary> read_onset(const std::filesystem::path& dir) {
  const std::string file = (dir / "summary.json").string();
  SHEARREV_ASSIGN_OR_RETURN(const json j,
                            detail::read_json_file(file, "the summary.json of `shearrev onset`"));
  return parse_onset_summary(j, file);
}

}  // namespace shearrev::results
