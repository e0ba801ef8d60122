// summary.json, eta_rev.csv and rates.csv of `shearrev reversal` (see reversal_run.hpp).
#include "results/reversal_run.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <utility>

#include "core/dataset.hpp"
#include "core/version.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
using nlohmann::json;

CalibrationRecord CalibrationRecord::of(const calibration::CalibratedTrace& trace,
                                        std::string block, bool direct) {
  return CalibrationRecord{.block = std::move(block),
                           .direct = direct,
                           .drift_removed = trace.drift_removed,
                           .drift_Pa_per_s = trace.drift_Pa_per_s,
                           .torque_offset_V = trace.torque_offset_V,
                           .strain_offset_V = trace.strain_offset_V,
                           .stress_resolution_Pa = trace.stress_resolution_Pa,
                           .torque_time_constant_s = trace.torque_time_constant_s,
                           .torque_time_constant_given = trace.torque_time_constant_known,
                           .stress_per_volt_Pa = trace.stress_per_volt_Pa,
                           .strain_per_volt = trace.strain_per_volt,
                           .has_baseline_before = trace.has_baseline_before,
                           .has_baseline_after = trace.has_baseline_after};
}

ProfileRecord ProfileRecord::of(const calibration::InstrumentProfile& profile) {
  return ProfileRecord{.path = profile.source_path,
                       .name = profile.name,
                       .valid_from = profile.valid_from,
                       .version = profile.version,
                       .derived_from = profile.derived_from};
}

namespace {

/// The keys of one summary (the file's, or one rate's in summary.by_rate).
json summary_fields(const reversal::ReversalSummary& s) {
  return {{"shear_rate_1_per_s", json_number(s.shear_rate_1_per_s)},
          {"n_reversals", s.n_reversals},
          {"eta_H", json_number(s.eta_H)},
          {"eta_H_stderr", json_number(s.eta_H_stderr)},
          {"eta_H_stderr_statistical", json_number(s.eta_H_stderr_statistical)},
          {"eta_H_stderr_systematic", json_number(s.eta_H_stderr_systematic)},
          {"eta_inf", json_number(s.eta_inf)},
          {"eta_inf_stderr", json_number(s.eta_inf_stderr)},
          {"eta_inf_stderr_statistical", json_number(s.eta_inf_stderr_statistical)},
          {"eta_inf_stderr_systematic", json_number(s.eta_inf_stderr_systematic)},
          {"eta_C", json_number(s.eta_C)},
          {"eta_C_stderr", json_number(s.eta_C_stderr)},
          {"eta_C_stderr_statistical", json_number(s.eta_C_stderr_statistical)},
          {"eta_C_stderr_systematic", json_number(s.eta_C_stderr_systematic)}};
}

/// The keys of one reversals[] record, once: the writer and the reader walk this list.
template <class R, class F>
void record_keys(R& rec, F&& f) {
  auto& d = rec.diagnostics;
  f("index", rec.index), f("used", rec.used), f("rate_group", rec.rate_group);
  f("time_s", rec.time_s), f("shear_rate_1_per_s", rec.shear_rate_1_per_s);
  f("eta_H", rec.eta_H), f("eta_H_stderr", rec.eta_H_stderr);
  f("eta_H_stderr_statistical", rec.eta_H_stderr_statistical);
  f("eta_H_stderr_systematic", rec.eta_H_stderr_systematic);
  f("eta_inf", rec.eta_inf), f("eta_inf_stderr", rec.eta_inf_stderr);
  f("eta_inf_stderr_statistical", rec.eta_inf_stderr_statistical);
  f("eta_inf_stderr_systematic", rec.eta_inf_stderr_systematic);
  f("eta_C", rec.eta_C), f("eta_C_stderr", rec.eta_C_stderr);
  f("eta_C_stderr_statistical", rec.eta_C_stderr_statistical);
  f("eta_C_stderr_systematic", rec.eta_C_stderr_systematic);
  f("window_start_strain", rec.window_start_strain), f("stress_before_Pa", rec.stress_before_Pa);
  f("stress_offset_Pa", rec.stress_offset_Pa);
  f("fitted_rate_1_per_s", rec.fitted_rate_1_per_s), f("leg_strain", rec.leg_strain);
  f("diagnostics.eta_min", d.eta_min), f("diagnostics.eta_min_strain", d.eta_min_strain);
  f("diagnostics.recovery_50_strain", d.recovery_50_strain);
  f("diagnostics.recovery_90_strain", d.recovery_90_strain);
  f("diagnostics.eta_before", d.eta_before),
      f("diagnostics.eta_before_stderr", d.eta_before_stderr);
  f("diagnostics.masked_samples", d.masked_samples);
  f("diagnostics.hydro_samples", d.hydro_samples);
  f("diagnostics.steady_samples", d.steady_samples);
  f("diagnostics.steady_drift_fraction", d.steady_drift_fraction);
  f("diagnostics.rate_window_s", d.rate_window_s);
  f("diagnostics.lag_fit_window_s", d.lag_fit_window_s);
  f("diagnostics.origin_time_s", d.origin_time_s), f("diagnostics.origin_strain", d.origin_strain);
  f("diagnostics.hydro_rate_fraction", d.hydro_rate_fraction);
  f("diagnostics.lag_correction", d.lag_correction);
  f("diagnostics.steady_slope", d.steady_slope);
  f("diagnostics.steady_slope_stderr", d.steady_slope_stderr);
}

json record_json(const reversal::ReversalRecord& rec) {
  return detail::write_object(rec, [](auto& x, auto&& f) { record_keys(x, f); });
}

/// One reversals[] record read back (results/json_fields.hpp's rules).
Expected<reversal::ReversalRecord> record_from_json(const json& j, const std::string& where) {
  reversal::ReversalRecord rec;
  SHEARREV_RETURN_IF_ERROR(
      detail::read_object(j, where, rec, [](auto& x, auto&& f) { record_keys(x, f); }));
  return rec;
}

}  // namespace

json reversal_summary_json(const ReversalRun& run) {
  const reversal::ReversalResult& r = run.result;
  const CalibrationRecord& c = run.calibration;
  json j;
  j["schema"] = kReversalSchema;
  j["inputs"] = json::array({{{"path", run.input_path}, {"sha256", run.input_sha256}}});
  j["eta0_Pa_s"] = run.eta0.eta0_Pa_s;
  j["temperature_C"] =
      run.eta0.temperature_C ? json_number(*run.eta0.temperature_C) : json(nullptr);
  j["eta0_source"] = run.eta0.source;
  json reversals = json::array();
  for (const auto& rec : r.reversals) reversals.push_back(record_json(rec));
  j["reversals"] = reversals;
  json summary = summary_fields(r.summary);
  json by_rate = json::array();
  for (const auto& g : r.by_rate) by_rate.push_back(summary_fields(g));
  summary["by_rate"] = by_rate;
  j["summary"] = summary;
  j["warnings"] = r.warnings;
  j["drift_removed"] = r.drift_removed;
  j["diagnostics"] = {
      {"masked_samples", r.masked_samples},
      {"analysed_samples", r.analysed_samples},
      {"legs", r.legs.size()},
      {"sample_interval_s", json_number(r.sample_interval_s)},
      {"strain_noise_rms", json_number(r.strain_noise_rms)},
      {"hysteresis_strain", json_number(r.hysteresis_strain)},
      {"antisymmetry_offset_Pa", json_number(r.antisymmetry_offset_Pa)},
      {"antisymmetry_offset_stderr_Pa", json_number(r.antisymmetry_offset_stderr_Pa)},
      {"offset_model", r.offset_model},
      {"lag_model_residual", json_number(r.lag_model_residual)},
      {"lag_model_residual_stderr", json_number(r.lag_model_residual_stderr)},
      {"offset_slope_Pa_per_s", json_number(r.offset_slope_Pa_per_s)}};
  j["calibration"] = {{"block", c.block},
                      {"direct", c.direct},
                      {"drift_removed", c.drift_removed},
                      {"drift_Pa_per_s", json_number(c.drift_Pa_per_s)},
                      {"torque_offset_V", json_number(c.torque_offset_V)},
                      {"strain_offset_V", json_number(c.strain_offset_V)},
                      {"stress_resolution_Pa", json_number(c.stress_resolution_Pa)},
                      {"torque_time_constant_s", json_number(c.torque_time_constant_s)},
                      {"torque_time_constant_given", c.torque_time_constant_given},
                      {"stress_per_volt_Pa", json_number(c.stress_per_volt_Pa)},
                      {"strain_per_volt", json_number(c.strain_per_volt)},
                      {"has_baseline_before", c.has_baseline_before},
                      {"has_baseline_after", c.has_baseline_after}};
  j["provenance"] = {
      {"version", kVersion},
      {"command", "shearrev reversal"},
      {"profile", run.profile.path},
      {"profile_info",
       {{"name", run.profile.name},
        {"valid_from", run.profile.valid_from},
        {"version", run.profile.version},
        {"derived_from", run.profile.derived_from}}},
      {"rate_normalisation", reversal::rate_normalisation_name(r.rate_normalisation)},
      {"transducer_time_constant_s", json_number(r.torque_time_constant_s)},
      {"lag_correction_applied", r.lag_corrected},
      {"stress_offset_model", r.offset_model},
      {"options", reversal_options_json(run.options)}};
  return j;
}

namespace {

// The JSON value of one option field, and the field read back from one.
json option_value(double v) { return json_number(v); }
json option_value(const std::optional<double>& v) { return v ? json_number(*v) : json(nullptr); }
json option_value(bool v) { return v; }
json option_value(int v) { return v; }
json option_value(std::size_t v) { return v; }
json option_value(reversal::RateNormalisation v) { return reversal::rate_normalisation_name(v); }
json option_value(reversal::AcrossReversalErrors v) {
  return reversal::across_reversal_errors_name(v);
}

Status option_error(std::string_view key, const json& value, std::string_view expected) {
  return make_error(ErrorCode::kParse, "provenance.options.{} = {}; expected {}", key, value.dump(),
                    expected);
}
Status read_option(std::string_view key, const json& v, double& out) {
  if (v.is_null()) {
    out = std::numeric_limits<double>::quiet_NaN();
    return Status::ok();
  }
  if (!v.is_number()) return option_error(key, v, "a number");
  out = v.get<double>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, std::optional<double>& out) {
  if (v.is_null()) {
    out.reset();
    return Status::ok();
  }
  if (!v.is_number()) return option_error(key, v, "a number or null");
  out = v.get<double>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, bool& out) {
  if (!v.is_boolean()) return option_error(key, v, "true or false");
  out = v.get<bool>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, int& out) {
  if (!v.is_number_integer()) return option_error(key, v, "an integer");
  out = v.get<int>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, std::size_t& out) {
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0)) {
    return option_error(key, v, "a non-negative integer");
  }
  out = v.get<std::size_t>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, reversal::RateNormalisation& out) {
  if (!v.is_string()) return option_error(key, v, "\"measured\" or \"nominal\"");
  auto parsed = reversal::parse_rate_normalisation(v.get<std::string>());
  if (!parsed) return parsed.error().with_context(fmt::format("provenance.options.{}", key));
  out = *parsed;
  return Status::ok();
}

Status read_option(std::string_view key, const json& v, reversal::AcrossReversalErrors& out) {
  if (!v.is_string()) return option_error(key, v, "\"spread_or_pooled\" or \"spread\"");
  auto parsed = reversal::parse_across_reversal_errors(v.get<std::string>());
  if (!parsed) return parsed.error().with_context(fmt::format("provenance.options.{}", key));
  out = *parsed;
  return Status::ok();
}

// "legs.fit_far_fraction" -> ("legs", "fit_far_fraction"); "steady_fraction" -> ("", ...).
std::pair<std::string_view, std::string_view> split_key(std::string_view name) {
  const auto dot = name.find('.');
  if (dot == std::string_view::npos) return {std::string_view(), name};
  return {name.substr(0, dot), name.substr(dot + 1)};
}

}  // namespace

json reversal_options_json(const reversal::ReversalOptions& options) {
  json j = json::object();
  reversal::ReversalOptions::visit(options, [&j](std::string_view name, const auto& field) {
    const auto [group, key] = split_key(name);
    if (group.empty()) {
      j[std::string(key)] = option_value(field);
    } else {
      j[std::string(group)][std::string(key)] = option_value(field);
    }
  });
  j["hydro_window_strain"] = {json_number(options.hydro_window_min_strain),
                              json_number(options.hydro_window_max_strain)};
  return j;
}

Expected<reversal::ReversalOptions> reversal_options_from_json(const json& options) {
  reversal::ReversalOptions o;
  if (!options.is_object()) {
    return make_error(ErrorCode::kParse, "provenance.options is {}; expected an object",
                      options.type_name());
  }
  // Files written before the window bounds had keys of their own hold only the pair.
  if (const auto w = options.find("hydro_window_strain"); w != options.end() && w->is_array() &&
                                                          w->size() == 2 && (*w)[0].is_number() &&
                                                          (*w)[1].is_number()) {
    o.hydro_window_min_strain = (*w)[0].get<double>();
    o.hydro_window_max_strain = (*w)[1].get<double>();
  }
  Status status = Status::ok();
  reversal::ReversalOptions::visit(o, [&](std::string_view name, auto& field) {
    if (!status) return;
    const auto [group, key] = split_key(name);
    const json* scope = &options;
    if (!group.empty()) {
      const auto g = options.find(std::string(group));
      if (g == options.end() || !g->is_object()) return;
      scope = &*g;
    }
    const auto v = scope->find(std::string(key));
    if (v == scope->end()) return;
    status = read_option(name, *v, field);
  });
  if (!status) return status.error();
  return o;
}

json reversal_provenance_json(const ReversalSummaryFile& f) {
  json p = f.provenance;
  p["calibration"] = f.calibration;
  p["eta0_source"] = f.eta0_source;
  return p;
}

Expected<ReversalSummaryFile> read_reversal_summary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kNotFound, "{}: cannot open the reversal summary", path);
  }
  std::stringstream text;
  text << in.rdbuf();
  return parse_reversal_summary(text.str(), path);
}

Expected<ReversalSummaryFile> parse_reversal_summary(std::string_view text,
                                                     const std::string& path) {
  const json s = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (s.is_discarded() || !s.is_object()) {
    return make_error(ErrorCode::kParse, "{}: not a JSON object; expected a reversal summary",
                      path);
  }
  const auto schema = s.find("schema");
  const std::string schema_text =
      schema != s.end() && schema->is_string() ? schema->get<std::string>() : std::string();
  if (schema_text != kReversalSchema) {
    return make_error(ErrorCode::kParse, "{}: schema '{}'; expected '{}'", path, schema_text,
                      kReversalSchema);
  }
  const auto number_at = [&](const json& obj, const char* key, std::string_view where,
                             bool required) -> Expected<double> {
    const auto it = obj.find(key);
    if (it == obj.end() || it->is_null()) {
      if (required) {
        return make_error(ErrorCode::kParse, "{}: {}{} missing; expected a number", path, where,
                          key);
      }
      return std::numeric_limits<double>::quiet_NaN();
    }
    if (!it->is_number()) {
      return make_error(ErrorCode::kParse, "{}: {}{} = {}; expected a number", path, where, key,
                        it->dump());
    }
    return it->get<double>();
  };
  ReversalSummaryFile f;
  f.path = path;
  SHEARREV_ASSIGN_OR_RETURN(f.eta0_Pa_s, number_at(s, "eta0_Pa_s", "", true));
  SHEARREV_ASSIGN_OR_RETURN(const double temperature, number_at(s, "temperature_C", "", false));
  if (std::isfinite(temperature)) f.temperature_C = temperature;
  if (const auto ins = s.find("inputs"); ins != s.end() && ins->is_array()) {
    for (const json& i : *ins) {
      const auto p = i.is_object() ? i.find("path") : i.end();
      if (i.is_object() && p != i.end() && p->is_string()) {
        f.inputs.push_back(p->get<std::string>());
        const auto h = i.find("sha256");
        f.input_sha256.push_back(h != i.end() && h->is_string() ? h->get<std::string>() : "");
      }
    }
  }
  const auto summary = s.find("summary");
  if (summary == s.end() || !summary->is_object()) {
    return make_error(ErrorCode::kParse, "{}: no \"summary\" object", path);
  }
  const auto read_one = [&](const json& g,
                            std::string_view where) -> Expected<reversal::ReversalSummary> {
    reversal::ReversalSummary r;
    SHEARREV_ASSIGN_OR_RETURN(r.shear_rate_1_per_s,
                              number_at(g, "shear_rate_1_per_s", where, false));
    SHEARREV_ASSIGN_OR_RETURN(const double n, number_at(g, "n_reversals", where, false));
    // A count: anything else (negative, fractional, absurdly large) reads as 0.
    r.n_reversals = std::isfinite(n) && n > 0.0 && n < 1e15 && n == std::floor(n)
                        ? static_cast<std::size_t>(n)
                        : 0;
    struct Field {
      const char* key;
      double* value;
    };
    const Field fields[] = {
        {"eta_H", &r.eta_H},
        {"eta_H_stderr", &r.eta_H_stderr},
        {"eta_H_stderr_statistical", &r.eta_H_stderr_statistical},
        {"eta_H_stderr_systematic", &r.eta_H_stderr_systematic},
        {"eta_inf", &r.eta_inf},
        {"eta_inf_stderr", &r.eta_inf_stderr},
        {"eta_inf_stderr_statistical", &r.eta_inf_stderr_statistical},
        {"eta_inf_stderr_systematic", &r.eta_inf_stderr_systematic},
        {"eta_C", &r.eta_C},
        {"eta_C_stderr", &r.eta_C_stderr},
        {"eta_C_stderr_statistical", &r.eta_C_stderr_statistical},
        {"eta_C_stderr_systematic", &r.eta_C_stderr_systematic},
    };
    for (const Field& field : fields) {
      SHEARREV_ASSIGN_OR_RETURN(*field.value, number_at(g, field.key, where, false));
    }
    return r;
  };
  if (const auto by = summary->find("by_rate");
      by != summary->end() && by->is_array() && !by->empty()) {
    for (std::size_t i = 0; i < by->size(); ++i) {
      SHEARREV_ASSIGN_OR_RETURN(auto r, read_one((*by)[i], fmt::format("summary.by_rate[{}].", i)));
      f.by_rate.push_back(r);
    }
  } else {
    SHEARREV_ASSIGN_OR_RETURN(auto r, read_one(*summary, "summary."));
    f.by_rate.push_back(r);
  }
  SHEARREV_ASSIGN_OR_RETURN(f.summary, read_one(*summary, "summary."));
  if (const auto recs = s.find("reversals"); recs != s.end() && recs->is_array()) {
    for (std::size_t i = 0; i < recs->size(); ++i) {
      SHEARREV_ASSIGN_OR_RETURN(
          auto rec, record_from_json((*recs)[i], fmt::format("{}: reversals[{}]", path, i)));
      f.reversals.push_back(rec);
    }
  }
  if (const auto w = s.find("warnings"); w != s.end() && w->is_array()) {
    for (const json& x : *w) {
      if (x.is_string()) f.warnings.push_back(x.get<std::string>());
    }
  }
  if (const auto e = s.find("eta0_source"); e != s.end() && e->is_string()) {
    f.eta0_source = e->get<std::string>();
  }
  if (const auto c = s.find("calibration"); c != s.end() && c->is_object()) f.calibration = *c;
  if (const auto p = s.find("provenance"); p != s.end() && p->is_object()) {
    f.provenance = *p;
    if (const auto o = p->find("options"); o != p->end() && o->is_object()) f.options_json = *o;
  }
  return f;
}

}  // namespace shearrev::results
