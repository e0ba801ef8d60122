#include "results/comparison.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The six values of a side or a difference, once, for comparison.json and comparison.csv.
template <class V, class F>
void value_keys(V& v, F&& f) {
  f("eta_H", v.eta_H), f("eta_H_stderr", v.eta_H_stderr), f("eta_inf", v.eta_inf);
  f("eta_inf_stderr", v.eta_inf_stderr), f("eta_C", v.eta_C), f("eta_C_stderr", v.eta_C_stderr);
}

template <class V>
json values_json(const V& v) {
  json j = json::object();
  value_keys(v, [&](const char* key, double x) { j[key] = json_number(x); });
  return j;
}

// A number at `key` of `obj` (results/json_fields.hpp's rules; absent reads as NaN here).
Status read_number(const json& obj, const char* key, double& out, const std::string& where) {
  out = kNaN;
  detail::Reader r{obj, where, {}};
  r(key, out);
  if (!r.error.empty()) return make_error(ErrorCode::kParse, "{}", r.error);
  return Status::ok();
}

template <class V>
Status read_values(const json& obj, const std::string& where, V& v) {
  value_keys(v, [](const char*, double& x) { x = kNaN; });
  return detail::read_object(obj, where, v, [](auto& x, auto&& f) { value_keys(x, f); });
}

std::vector<std::string> strings_at(const json& obj, const char* key) {
  std::vector<std::string> out;
  const auto it = obj.find(key);
  if (it == obj.end() || !it->is_array()) return out;
  for (const json& e : *it) {
    if (e.is_string()) out.push_back(e.get<std::string>());
  }
  return out;
}

std::string string_at(const json& obj, const char* key) {
  const auto it = obj.find(key);
  return it != obj.end() && it->is_string() ? it->get<std::string>() : std::string();
}

}  // namespace

ReadoffPoint ReadoffPoint::of(const reversal::ReversalSummary& summary, std::string path,
                              double rate_1_per_s) {
  ReadoffPoint p;
  p.path = std::move(path);
  p.rate_1_per_s = rate_1_per_s;
  p.eta_H = summary.eta_H;
  p.eta_H_stderr = summary.eta_H_stderr;
  p.eta_inf = summary.eta_inf;
  p.eta_inf_stderr = summary.eta_inf_stderr;
  p.eta_C = summary.eta_C;
  p.eta_C_stderr = summary.eta_C_stderr;
  return p;
}

Difference Difference::of(const ReadoffPoint& simulation, const ReadoffPoint& experiment) {
  auto quad = [](double a, double b) { return std::sqrt(a * a + b * b); };
  return Difference{.eta_H = simulation.eta_H - experiment.eta_H,
                    .eta_H_stderr = quad(simulation.eta_H_stderr, experiment.eta_H_stderr),
                    .eta_inf = simulation.eta_inf - experiment.eta_inf,
                    .eta_inf_stderr = quad(simulation.eta_inf_stderr, experiment.eta_inf_stderr),
                    .eta_C = simulation.eta_C - experiment.eta_C,
                    .eta_C_stderr = quad(simulation.eta_C_stderr, experiment.eta_C_stderr)};
}

Pairing pair_by_reduced_stress(std::span<const ReadoffPoint> experiment,
                               std::span<const ReadoffPoint> simulation, double sigma0_Pa,
                               double tolerance) {
  Pairing out;
  std::vector<bool> used(simulation.size(), false);
  for (const ReadoffPoint& p : experiment) {
    const double reduced = p.stress_Pa / sigma0_Pa;
    std::size_t best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < simulation.size(); ++k) {
      const double d = std::abs(std::log(reduced / simulation[k].stress_reduced));
      if (d < best_d) {
        best_d = d;
        best = k;
      }
    }
    if (!(best_d <= std::log(tolerance))) {
      out.warnings.push_back(fmt::format(
          "experiment {} (stress {:.4g} Pa, reduced {:.4g}): no simulated run within a factor "
          "{} in reduced stress; not compared",
          p.path, p.stress_Pa, reduced, tolerance));
      continue;
    }
    used[best] = true;
    out.rates.push_back(MatchedRate{.experiment = p,
                                    .simulation = simulation[best],
                                    .stress_reduced = reduced,
                                    .difference = Difference::of(simulation[best], p)});
  }
  for (std::size_t k = 0; k < simulation.size(); ++k) {
    if (!used[k]) {
      out.warnings.push_back(
          fmt::format("simulated run {} (reduced stress {:.4g}) matched no experimental rate",
                      simulation[k].path, simulation[k].stress_reduced));
    }
  }
  return out;
}

json comparison_json(const Comparison& c) {
  json rates = json::array();
  for (const MatchedRate& m : c.rates) {
    rates.push_back({{"shear_rate_1_per_s", json_number(m.experiment.rate_1_per_s)},
                     {"stress_Pa", json_number(m.experiment.stress_Pa)},
                     {"stress_reduced", json_number(m.stress_reduced)},
                     {"experiment", values_json(m.experiment)},
                     {"simulation", values_json(m.simulation)},
                     {"simulation_run", m.simulation.path},
                     {"simulation_stress_reduced", json_number(m.simulation.stress_reduced)},
                     {"difference", values_json(m.difference)}});
  }
  const StressScale& s = c.stress_scale;
  return {{"schema", kComparisonSchema},
          {"tool_version", c.tool_version},
          {"experiment", {{"path", c.experiment_path}, {"inputs", c.experiment_inputs}}},
          {"simulation", {{"path", c.simulation_path}, {"runs", c.simulation_runs}}},
          {"stress_scale",
           {{"sigma0_Pa", json_number(s.sigma0_Pa)},
            {"sigma0_Pa_stderr", json_number(s.sigma0_Pa_stderr)},
            {"critical_load_N", json_number(s.critical_load_N)},
            {"radius_m", json_number(s.radius_m)},
            {"source", s.source}}},
          {"rates", rates},
          {"warnings", c.warnings},
          {"provenance",
           {{"version", c.tool_version},
            {"command", "shearrev compare"},
            {"match",
             {{"by", "reduced stress, nearest in ln"}, {"tolerance_factor", c.match_tolerance}}},
            {"reversal_options", c.reversal_options},
            {"simulation_profile", "calibration/direct_stress_strain.toml (embedded)"}}}};
}

json comparison_provenance_json(const Comparison& c) {
  json p = comparison_json(c)["provenance"];
  p["tool_version"] = c.tool_version;
  return p;
}

std::string comparison_csv_header() {
  std::string h = "shear_rate_1_per_s,stress_Pa,stress_reduced";
  const Difference names;
  for (const char* side : {"exp_", "sim_", "diff_"}) {
    value_keys(names, [&](const char* key, double) { h += fmt::format(",{}{}", side, key); });
  }
  return h + "\n";
}

std::string comparison_csv(const Comparison& c) {
  std::string out = comparison_csv_header();
  for (const MatchedRate& m : c.rates) {
    out += csv_cell(m.experiment.rate_1_per_s) + "," + csv_cell(m.experiment.stress_Pa) + "," +
           csv_cell(m.stress_reduced);
    auto cells = [&](const auto& v) {
      value_keys(v, [&](const char*, double x) { out += "," + csv_cell(x); });
    };
    cells(m.experiment);
    cells(m.simulation);
    cells(m.difference);
    out += "\n";
  }
  return out;
}

Status write_comparison(const std::filesystem::path& dir, const Comparison& c) {
  std::string exp_curves = matched_curves_header();
  std::string sim_curves = exp_curves;
  for (const MatchedRate& m : c.rates) {
    exp_curves += matched_curve_rows(m.experiment.curve, m.experiment.rate_1_per_s);
    sim_curves += matched_curve_rows(m.simulation.curve, m.experiment.rate_1_per_s);
  }
  for (const auto& [name, text] :
       {std::pair<const char*, std::string>{"comparison.json", comparison_json(c).dump(2) + "\n"},
        {"comparison.csv", comparison_csv(c)},
        {"eta_rev_experiment.csv", exp_curves},
        {"eta_rev_simulation.csv", sim_curves}}) {
    SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / name, text));
  }
  return Status::ok();
}

Expected<Comparison> parse_comparison(const json& j, const std::string& file) {
  if (!j.is_object() || string_at(j, "schema") != kComparisonSchema) {
    return make_error(ErrorCode::kParse, "{}: schema '{}'; expected '{}'", file,
                      printable_name(j.is_object() ? string_at(j, "schema") : std::string()),
                      kComparisonSchema);
  }
  Comparison c;
  c.tool_version = string_at(j, "tool_version");
  const json empty = json::object();
  const auto object_at = [&](const json& o, const char* key) -> const json& {
    const auto it = o.find(key);
    return it != o.end() && it->is_object() ? *it : empty;
  };
  const json& experiment = object_at(j, "experiment");
  c.experiment_path = string_at(experiment, "path");
  c.experiment_inputs = strings_at(experiment, "inputs");
  const json& simulation = object_at(j, "simulation");
  c.simulation_path = string_at(simulation, "path");
  c.simulation_runs = strings_at(simulation, "runs");
  const json& scale = object_at(j, "stress_scale");
  const std::string where = file + ": stress_scale";
  SHEARREV_RETURN_IF_ERROR(read_number(scale, "sigma0_Pa", c.stress_scale.sigma0_Pa, where));
  SHEARREV_RETURN_IF_ERROR(
      read_number(scale, "sigma0_Pa_stderr", c.stress_scale.sigma0_Pa_stderr, where));
  SHEARREV_RETURN_IF_ERROR(
      read_number(scale, "critical_load_N", c.stress_scale.critical_load_N, where));
  SHEARREV_RETURN_IF_ERROR(read_number(scale, "radius_m", c.stress_scale.radius_m, where));
  c.stress_scale.source = string_at(scale, "source");
  const auto rates = j.find("rates");
  if (rates == j.end() || !rates->is_array()) {
    return make_error(ErrorCode::kParse, "{}: no \"rates\" array", file);
  }
  for (std::size_t k = 0; k < rates->size(); ++k) {
    const json& r = (*rates)[k];
    const std::string at = fmt::format("{}: rates[{}]", file, k);
    if (!r.is_object()) return make_error(ErrorCode::kParse, "{}: expected an object", at);
    MatchedRate m;
    SHEARREV_RETURN_IF_ERROR(read_number(r, "shear_rate_1_per_s", m.experiment.rate_1_per_s, at));
    SHEARREV_RETURN_IF_ERROR(read_number(r, "stress_Pa", m.experiment.stress_Pa, at));
    SHEARREV_RETURN_IF_ERROR(read_number(r, "stress_reduced", m.stress_reduced, at));
    SHEARREV_RETURN_IF_ERROR(
        read_number(r, "simulation_stress_reduced", m.simulation.stress_reduced, at));
    SHEARREV_RETURN_IF_ERROR(
        read_values(object_at(r, "experiment"), at + ".experiment", m.experiment));
    SHEARREV_RETURN_IF_ERROR(
        read_values(object_at(r, "simulation"), at + ".simulation", m.simulation));
    SHEARREV_RETURN_IF_ERROR(
        read_values(object_at(r, "difference"), at + ".difference", m.difference));
    m.simulation.path = string_at(r, "simulation_run");
    m.simulation.rate_1_per_s = kNaN;  // not in the file
    c.rates.push_back(std::move(m));
  }
  c.warnings = strings_at(j, "warnings");
  const json& provenance = object_at(j, "provenance");
  const json& match = object_at(provenance, "match");
  SHEARREV_RETURN_IF_ERROR(
      read_number(match, "tolerance_factor", c.match_tolerance, file + ": provenance.match"));
  const auto options = provenance.find("reversal_options");
  if (options != provenance.end()) c.reversal_options = *options;
  return c;
}

Expected<Comparison> read_comparison(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "comparison.json";
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kNotFound, "{}: cannot open the comparison", file.string());
  }
  std::stringstream text;
  text << in.rdbuf();
  const json j = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return make_error(ErrorCode::kParse, "{}: not valid JSON; expected a comparison",
                      file.string());
  }
  return parse_comparison(j, file.string());
}

}  // namespace shearrev::results
