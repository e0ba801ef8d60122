#include "results/eta0_fit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "results/flow_tables.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
namespace {

using detail::read_object;
using detail::write_object;
using nlohmann::json;

// The plain keys of states[]; the plateau's estimator, rate range, selection and offsets, and
// the flags, non-positive points and ln residual are written beside them.
template <class P, class F>
void plateau_keys(P& p, F&& f) {
  f("label", p.label), f("temperature_C", p.temperature_C), f("eta0_Pa_s", p.eta0_Pa_s);
  f("eta0_Pa_s_stderr", p.eta0_Pa_s_stderr), f("n_points", p.n_points);
  f("n_flagged", p.n_flagged), f("n_plateau_points", p.n_plateau_points);
  f("torque_floor_N_m", p.torque_floor_N_m), f("relative_noise", p.relative_noise);
  f("absolute_noise_Pa", p.absolute_noise_Pa);
}

template <class S, class F>
void flag_keys(S& s, F&& f) {
  f("n_points", s.n_points), f("n_usable", s.n_usable);
  f("n_below_torque_resolution", s.n_below_torque_resolution);
  f("n_non_positive_stress", s.n_non_positive_stress);
  f("n_non_positive_viscosity", s.n_non_positive_viscosity);
  f("n_non_positive_shear_rate", s.n_non_positive_shear_rate), f("n_not_finite", s.n_not_finite);
}

template <class S, class F>
void summary_keys(S& s, F&& f) {
  f("rms_ln_residual", s.fit.rms_ln_residual), f("n_temperatures", s.fit.n_temperatures);
  f("warnings", s.warnings);
}

json or_null(bool present, double v) { return present ? json_number(v) : json(nullptr); }

Error bad(const std::string& file, const std::string& key, const std::string& why) {
  return make_error(ErrorCode::kParse, "{}: {}: {}", file, key, why);
}

Status read_covariance(const json& c, const std::string& file, fit::Eta0Fit& model) {
  if (!c.is_object() || !c.contains("names") || !c["names"].is_array() || !c.contains("matrix") ||
      !c["matrix"].is_array()) {
    return bad(file, "covariance", "expected {names: [...], matrix: [[...]]}");
  }
  const std::size_t k = c["names"].size();
  for (std::size_t i = 0; i < k; ++i) {
    if (!c["names"][i].is_string()) {
      return bad(file, fmt::format("covariance.names[{}]", i), "not a string");
    }
    std::string name = c["names"][i].get<std::string>();
    if (name == eta0_contract_name(model.model, "A_Pa_s")) name = "A_Pa_s";
    if (fit::find_parameter(model.parameters, name) == nullptr) {
      return bad(file, fmt::format("covariance.names[{}]", i),
                 fmt::format("'{}' is not one of the parameters", printable_name(name)));
    }
    model.covariance_names.push_back(std::move(name));
  }
  if (c["matrix"].size() != k) {
    return bad(file, "covariance.matrix",
               fmt::format("{} rows; expected {}", c["matrix"].size(), k));
  }
  for (std::size_t i = 0; i < k; ++i) {
    const json& row = c["matrix"][i];
    if (!row.is_array() || row.size() != k) {
      return bad(file, fmt::format("covariance.matrix[{}]", i),
                 fmt::format("not a row of {} numbers", k));
    }
    for (std::size_t j = 0; j < k; ++j) {
      if (!row[j].is_number() && !row[j].is_null()) {
        return bad(file, fmt::format("covariance.matrix[{}][{}]", i, j), "not a number");
      }
      model.covariance.push_back(row[j].is_null() ? std::nan("") : row[j].get<double>());
    }
  }
  return Status::ok();
}

}  // namespace

std::string eta0_contract_name(fit::Eta0ModelKind model, const std::string& name) {
  return (model == fit::Eta0ModelKind::kVft && name == "A_Pa_s") ? "A" : name;
}

json eta0_summary_json(const Eta0Summary& s) {
  const fit::Eta0Fit& fit = s.fit;
  json states = json::array();
  for (std::size_t i = 0; i < s.states.size(); ++i) {
    const Eta0State& st = s.states[i];
    const fit::PlateauViscosity& p = st.plateau;
    json j = write_object(p, [](auto& x, auto&& f) { plateau_keys(x, f); });
    j["flags"] =
        st.flags ? write_object(*st.flags, [](auto& x, auto&& f) { flag_keys(x, f); }) : json();
    j["non_positive"] = st.non_positive ? detail::left_out_json(*st.non_positive) : json();
    j["plateau"] = std::string(fit::plateau_estimator_name(p.estimator));
    j["plateau_rate_range_1_per_s"] = {json_number(p.plateau_rate_min_1_per_s),
                                       json_number(p.plateau_rate_max_1_per_s)};
    j["plateau_selection"] = p.plateau_selection.empty() ? json() : json(p.plateau_selection);
    j["offset_Pa"] = or_null(p.has_offset, p.offset_Pa);
    j["offset_Pa_stderr"] = or_null(p.has_offset, p.offset_Pa_stderr);
    j["torque_offset_N_m"] = or_null(p.has_offset, p.torque_offset_N_m);
    j["ln_residual"] = or_null(i < fit.ln_residuals.size(),
                               i < fit.ln_residuals.size() ? fit.ln_residuals[i] : 0.0);
    states.push_back(std::move(j));
  }
  const auto to_file = [&](const std::string& n) { return eta0_contract_name(fit.model, n); };
  json covariance = nullptr;
  if (!fit.covariance_names.empty()) {
    const std::size_t k = fit.covariance_names.size();
    json names = json::array(), matrix = json::array();
    for (const auto& name : fit.covariance_names) names.push_back(to_file(name));
    for (std::size_t i = 0; i < k; ++i) {
      json row = json::array();
      for (std::size_t j = 0; j < k; ++j) {
        row.push_back(i * k + j < fit.covariance.size() ? json_number(fit.covariance[i * k + j])
                                                        : json());
      }
      matrix.push_back(std::move(row));
    }
    covariance = {{"names", names}, {"matrix", matrix}};
  }
  const bool has_tref =
      fit.model == fit::Eta0ModelKind::kArrhenius || fit.model == fit::Eta0ModelKind::kWlf;
  json j = write_object(s, [](auto& x, auto&& f) { summary_keys(x, f); });
  j["schema"] = kEta0Schema;
  j["model"] = std::string(fit::eta0_model_name(fit.model));
  j["parameters"] = detail::parameters_json(fit.parameters, to_file);
  j["T_ref_C"] = or_null(has_tref, fit.reference_temperature_C);
  j["covariance"] = std::move(covariance);
  j["plateau"] = s.plateau.empty() ? json() : json(s.plateau);
  j["states"] = std::move(states);
  j["solver"] = detail::solver_json(fit.solver, /*brief=*/true);
  if (s.provenance) j["provenance"] = flow_provenance_json(*s.provenance);
  return j;
}

std::string eta0_csv(const Eta0Summary& s) {
  std::vector<Eta0Row> rows;
  for (const auto& st : s.states) {
    const auto& p = st.plateau;
    rows.push_back({.temperature_C = p.temperature_C,
                    .eta0_Pa_s = p.eta0_Pa_s,
                    .eta0_Pa_s_stderr = p.eta0_Pa_s_stderr,
                    .n_points = p.n_points});
  }
  return to_csv(rows);
}

std::string eta0_model_curve_csv(const Eta0Summary& s) {
  std::vector<Eta0ModelRow> rows;
  if (s.states.empty()) return to_csv(rows);
  double lo = s.states.front().plateau.temperature_C, hi = lo;
  for (const auto& st : s.states) {
    lo = std::min(lo, st.plateau.temperature_C);
    hi = std::max(hi, st.plateau.temperature_C);
  }
  constexpr int kRows = 101;
  for (int k = 0; k < kRows; ++k) {
    const double t = lo + (hi - lo) * k / (kRows - 1.0);
    const auto eta0 = s.fit.eta0_at(t);
    if (!eta0 || !std::isfinite(*eta0)) continue;
    rows.push_back({.temperature_C = t, .eta0_model_Pa_s = *eta0});
  }
  return to_csv(rows);
}

Status write_eta0(const std::filesystem::path& dir, const Eta0Summary& s) {
  return detail::write_files(dir, {{kEta0CsvFile, eta0_csv(s)},
                                   {kModelCurveCsvFile, eta0_model_curve_csv(s)},
                                   {"summary.json", eta0_summary_json(s).dump(2) + "\n"}});
}

Expected<Eta0Summary> parse_eta0_summary(const json& j, const std::string& file) {
  SHEARREV_RETURN_IF_ERROR(detail::check_schema(j, file, kEta0Schema, /*required=*/false));
  Eta0Summary s;
  fit::Eta0Fit& model = s.fit;
  if (!j.contains("model") || !j["model"].is_string()) {
    return bad(file, "model",
               "missing or not a string; expected the summary.json of `shearrev eta0`");
  }
  if (!j.contains("parameters") || !j["parameters"].is_object()) {
    return bad(file, "parameters",
               "missing or not an object; expected the summary.json of `shearrev eta0`");
  }
  auto kind = fit::parse_eta0_model(j["model"].get<std::string>());
  if (!kind) return kind.error().with_context(file + ": model");
  model.model = *kind;
  SHEARREV_RETURN_IF_ERROR(detail::read_parameters(
      j["parameters"], file + ": parameters", model.parameters, [&](const std::string& name) {
        return name == eta0_contract_name(model.model, "A_Pa_s") ? std::string("A_Pa_s") : name;
      }));
  if (const auto* tref = fit::find_parameter(model.parameters, "T_ref_C")) {
    model.reference_temperature_C = tref->value;
  }
  if (const auto t = j.find("T_ref_C"); t != j.end() && t->is_number()) {
    model.reference_temperature_C = t->get<double>();
  }
  if (const auto c = j.find("covariance"); c != j.end() && !c->is_null()) {
    SHEARREV_RETURN_IF_ERROR(read_covariance(*c, file, model));
  }
  SHEARREV_RETURN_IF_ERROR(read_object(j, file, s, [](auto& x, auto&& f) { summary_keys(x, f); }));
  if (const auto p = j.find("plateau"); p != j.end() && p->is_string()) s.plateau = *p;
  if (const auto solver = j.find("solver"); solver != j.end()) {
    SHEARREV_RETURN_IF_ERROR(detail::read_solver(*solver, file + ": solver", model.solver));
  }
  const auto read_state = [&](const json& e, const std::string& at) -> Status {
    Eta0State st;
    fit::PlateauViscosity& p = st.plateau;
    SHEARREV_RETURN_IF_ERROR(read_object(e, at, p, [](auto& x, auto&& f) { plateau_keys(x, f); }));
    if (const auto flags = e.find("flags"); flags != e.end() && !flags->is_null()) {
      st.flags.emplace();
      SHEARREV_RETURN_IF_ERROR(read_object(*flags, at + ".flags", *st.flags,
                                           [](auto& x, auto&& f) { flag_keys(x, f); }));
    }
    if (const auto np = e.find("non_positive"); np != e.end() && !np->is_null()) {
      st.non_positive.emplace();
      SHEARREV_RETURN_IF_ERROR(detail::read_left_out(*np, at + ".non_positive", *st.non_positive));
    }
    std::string estimator;
    double offset = std::nan(""), offset_se = std::nan(""), torque_offset = std::nan("");
    double ln_residual = std::nan("");
    json range, selection;
    SHEARREV_RETURN_IF_ERROR(read_object(e, at, p, [&](auto&, auto&& f) {
      f("plateau", estimator), f("offset_Pa", offset), f("offset_Pa_stderr", offset_se);
      f("torque_offset_N_m", torque_offset), f("ln_residual", ln_residual);
      f("plateau_rate_range_1_per_s", range), f("plateau_selection", selection);
    }));
    if (!estimator.empty()) {
      auto est = fit::parse_plateau_estimator(estimator);
      if (!est) return est.error().with_context(at + ".plateau");
      p.estimator = *est;
    }
    p.has_offset = e.contains("offset_Pa") && e["offset_Pa"].is_number();
    if (p.has_offset) p.offset_Pa = offset, p.offset_Pa_stderr = offset_se;
    p.torque_offset_N_m = torque_offset;
    if (range.is_array() && range.size() == 2) {
      p.plateau_rate_min_1_per_s = range[0].is_number() ? range[0].get<double>() : std::nan("");
      p.plateau_rate_max_1_per_s = range[1].is_number() ? range[1].get<double>() : std::nan("");
    }
    if (selection.is_string()) p.plateau_selection = selection.get<std::string>();
    model.ln_residuals.push_back(ln_residual);
    s.states.push_back(std::move(st));
    return Status::ok();
  };
  SHEARREV_RETURN_IF_ERROR(detail::read_array(j, "states", file + ": ", read_state));
  SHEARREV_RETURN_IF_ERROR(detail::read_provenance(j, file, s.provenance));
  return s;
}

Expected<Eta0Summary> read_eta0(const std::filesystem::path& path) {
  std::error_code ec;
  const std::filesystem::path file =
      std::filesystem::is_directory(path, ec) ? path / "summary.json" : path;
  SHEARREV_ASSIGN_OR_RETURN(
      const json j, detail::read_json_file(file.string(), "the summary.json of `shearrev eta0`"));
  return parse_eta0_summary(j, file.string());
}

Expected<fit::Eta0Fit> read_solvent_model(const std::filesystem::path& file) {
  SHEARREV_ASSIGN_OR_RETURN(Eta0Summary s, read_eta0(file));
  fit::Eta0Fit model = std::move(s.fit);
  std::vector<const char*> needed;
  switch (model.model) {
    case fit::Eta0ModelKind::kArrhenius:
      needed = {"eta_ref_Pa_s", "Ea_over_R_K", "T_ref_C"};
      break;
    case fit::Eta0ModelKind::kVft:
      needed = {"A_Pa_s", "B_K", "T0_K"};
      break;
    case fit::Eta0ModelKind::kWlf:
      needed = {"eta_ref_Pa_s", "C1", "C2_K", "T_ref_C"};
      break;
    case fit::Eta0ModelKind::kCheng:
      needed = {"glycerol_mass_fraction"};
      break;
  }
  for (const char* name : needed) {
    if (fit::find_parameter(model.parameters, name) == nullptr) {
      return make_error(ErrorCode::kParse, "{}: parameters.{} missing for model {}", file.string(),
                        name, fit::eta0_model_name(model.model));
    }
  }
  return model;
}

}  // namespace shearrev::results
