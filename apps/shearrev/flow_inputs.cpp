#include "apps/shearrev/flow_inputs.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <system_error>

#include "apps/shearrev/reversal_pipeline.hpp"
#include "core/atomic_file.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "results/format.hpp"
#include "results/rates_table.hpp"

namespace shearrev::app {
namespace fs = std::filesystem;
using nlohmann::json;

// The app's names for lib/results' one number formatter.
json json_number(double v) { return results::json_number(v); }
std::string csv_number(double v) { return results::csv_cell(v); }
std::string csv_text(const std::string& s) { return results::csv_field(s); }

void add_block_temperature_options(CLI::App* sub, BlockTemperatures& temperatures) {
  sub->add_option("--temperatures", temperatures.in_block_order,
                  "Temperatures [degC] of the blocks, in block order over every input "
                  "(comma-separated); they replace the files' own")
      ->delimiter(',');
  sub->add_option("--block-temperature", temperatures.by_name,
                  "NAME=T: temperature T [degC] of the block NAME (repeatable); replaces the "
                  "file's own");
}

Status assign_block_temperatures(std::vector<Dataset*>& datasets,
                                 const BlockTemperatures& temperatures) {
  if (temperatures.empty()) return Status::ok();
  std::vector<Block*> blocks;
  std::string listed;
  for (Dataset* d : datasets) {
    for (Block& b : d->blocks) {
      blocks.push_back(&b);
      if (!listed.empty()) listed += ", ";
      listed += fmt::format("'{}' ({})", b.name, d->path);
    }
  }
  auto check = [](double t, const std::string& where) -> Status {
    if (!(std::isfinite(t) && t > -flow::kZeroCelsiusInKelvin)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: temperature {} C; expected a finite temperature above absolute "
                        "zero",
                        where, t);
    }
    return Status::ok();
  };
  if (!temperatures.in_block_order.empty()) {
    if (temperatures.in_block_order.size() != blocks.size()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "--temperatures gives {} temperatures but the inputs have {} blocks ({}); "
                        "expected one per block, in order",
                        temperatures.in_block_order.size(), blocks.size(), listed);
    }
    for (std::size_t k = 0; k < blocks.size(); ++k) {
      SHEARREV_RETURN_IF_ERROR(
          check(temperatures.in_block_order[k], fmt::format("--temperatures value {}", k + 1)));
      blocks[k]->properties.set(flow::kTemperatureOverrideProperty,
                                fmt::format("{}", temperatures.in_block_order[k]));
    }
  }
  for (const std::string& given : temperatures.by_name) {
    const std::size_t eq = given.rfind('=');
    double t = 0.0;
    const std::string value = eq == std::string::npos ? std::string() : given.substr(eq + 1);
    const char* first = value.data();
    const auto [ptr, ec] = std::from_chars(first, first + value.size(), t);
    if (eq == std::string::npos || eq == 0 || value.empty() || ec != std::errc() ||
        ptr != first + value.size()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "--block-temperature '{}': expected NAME=T with T in degC (e.g. "
                        "--block-temperature \"0.68=97\")",
                        given);
    }
    const std::string name = given.substr(0, eq);
    SHEARREV_RETURN_IF_ERROR(check(t, fmt::format("--block-temperature '{}'", given)));
    bool found = false;
    for (Block* b : blocks) {
      if (b->name != name) continue;
      b->properties.set(flow::kTemperatureOverrideProperty, fmt::format("{}", t));
      found = true;
    }
    if (!found) {
      return make_error(ErrorCode::kNotFound,
                        "--block-temperature '{}': no block is named '{}'; the blocks are: {}",
                        given, name, listed);
    }
  }
  return Status::ok();
}

json non_positive_json(const flow::FlowCurve& flagged) {
  struct Kind {
    std::uint32_t bit;
    const char* quantity;
    const char* condition;
    const std::string* channel;
  };
  const Kind kinds[] = {
      {flow::kFlagNonPositiveStress, "stress", "<= 0", &flagged.stress_channel},
      {flow::kFlagNonPositiveViscosity, "viscosity", "<= 0", &flagged.viscosity_channel},
      {flow::kFlagNonPositiveShearRate, "shear rate", "<= 0", &flagged.shear_rate_channel},
      {flow::kFlagNotFinite, "stress, rate or viscosity", "not finite", nullptr},
  };
  json out = json::array();
  for (const Kind& k : kinds) {
    json points = json::array();
    for (std::size_t i = 0; i < flagged.points.size(); ++i) {
      if ((flagged.points[i].flags & k.bit) != 0) points.push_back(i);
    }
    if (points.empty()) continue;
    out.push_back({{"quantity", k.quantity},
                   {"channel",
                    k.channel != nullptr && !k.channel->empty() ? json(*k.channel) : json(nullptr)},
                   {"condition", k.condition},
                   {"n_points", points.size()},
                   {"points", points}});
  }
  return out;
}

Status strict_check(const flow::FlaggedCurve& flagged) {
  if (flagged.summary.n_non_positive_or_not_finite == 0) return Status::ok();
  std::string detail;
  for (const auto& w : flagged.summary.warnings) {
    if (w.find("left out (a log-log fit") != std::string::npos) detail = w;
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "{}; --strict makes non-positive or non-finite points an error (without it "
                    "they are left out with a warning)",
                    detail.empty() ? flagged.curve.label : detail);
}

Expected<FlowInputs> read_flow_inputs(const std::vector<std::string>& paths,
                                      const flow::FlowChannelNames& names,
                                      const BlockTemperatures& temperatures) {
  FlowInputs out;
  // Flow-curve files are read first, so that --temperatures can be checked against every
  // block of every input before any curve is made.
  struct Pending {
    fs::path path;
    std::string hash;
    Dataset data;
    std::size_t provenance_index = 0;  ///< its place in out.provenance (input order)
  };
  std::vector<Pending> pending;
  for (const auto& given : paths) {
    fs::path path = given;
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
      path /= "rates.csv";
      if (!fs::exists(path, ec)) {
        return make_error(ErrorCode::kNotFound,
                          "{}: a directory without rates.csv; expected a file, or the output "
                          "directory of `shearrev reversal`",
                          given);
      }
    }
    SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
    const std::string hash = sha256_hex(bytes);
    if (results::looks_like_rates_table(bytes)) {
      SHEARREV_ASSIGN_OR_RETURN(flow::ReversalRatesTable table,
                                results::parse_rates_table(bytes, path.string()));
      if (table.rows.empty()) {
        return make_error(ErrorCode::kNotFound,
                          "{}: no rows after the header; expected one row per analysed input",
                          path.string());
      }
      out.provenance.push_back({{"path", path.string()},
                                {"sha256", hash},
                                {"kind", "reversal rates"},
                                {"n_rows", table.rows.size()}});
      out.rates.push_back(std::move(table));
      continue;
    }
    SHEARREV_ASSIGN_OR_RETURN(Dataset data, io::read_any(path));
    pending.push_back({path, hash, std::move(data), out.provenance.size()});
    out.provenance.push_back(nullptr);
  }
  std::vector<Dataset*> datasets;
  for (auto& p : pending) datasets.push_back(&p.data);
  SHEARREV_RETURN_IF_ERROR(assign_block_temperatures(datasets, temperatures));
  for (auto& [path, hash, data, index] : pending) {
    SHEARREV_ASSIGN_OR_RETURN(flow::FlowTable table, flow::flow_curves_from_dataset(data, names));
    for (auto& w : table.warnings) out.warnings.push_back(std::move(w));
    out.provenance[index] = {{"path", path.string()},
                             {"sha256", hash},
                             {"kind", "flow curves"},
                             {"format", data.format},
                             {"n_states", table.curves.size()}};
    for (auto& c : table.curves) {
      // Labels name the file too, so every later message about a state names its file.
      if (c.label != path.string()) c.label = fmt::format("{}: {}", path.string(), c.label);
      out.curves.push_back(std::move(c));
    }
  }
  return out;
}

json provenance_json(const json& inputs, const json& options) {
  return {
      {"tool", "shearrev"}, {"tool_version", kVersion}, {"inputs", inputs}, {"options", options}};
}

Status write_outputs(const fs::path& dir,
                     const std::vector<std::pair<std::string, std::string>>& files) {
  SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(dir));
  for (const auto& [name, content] : files) {
    SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / name, content));
  }
  return Status::ok();
}

Expected<fit::Eta0Fit> load_solvent_model(const fs::path& path) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  const json j = json::parse(bytes, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return make_error(ErrorCode::kParse,
                      "{}: not JSON; expected the summary.json of `shearrev "
                      "eta0`",
                      path.string());
  }
  if (!j.contains("model") || !j["model"].is_string()) {
    return make_error(ErrorCode::kParse,
                      "{}: key 'model' missing or not a string; expected the summary.json of "
                      "`shearrev eta0`",
                      path.string());
  }
  if (!j.contains("parameters") || !j["parameters"].is_object()) {
    return make_error(ErrorCode::kParse,
                      "{}: key 'parameters' missing or not an object; expected the summary.json "
                      "of `shearrev eta0`",
                      path.string());
  }
  auto kind = fit::parse_eta0_model(j["model"].get<std::string>());
  if (!kind) return kind.error().with_context(path.string() + ": key 'model'");
  fit::Eta0Fit model;
  model.model = *kind;
  for (const auto& [name, p] : j["parameters"].items()) {
    if (!p.is_object() || !p.contains("value") || !p["value"].is_number()) {
      return make_error(ErrorCode::kParse, "{}: parameters.{}: no numeric 'value'", path.string(),
                        name);
    }
    fit::FittedParameter fp;
    fp.name = (model.model == fit::Eta0ModelKind::kVft && name == "A") ? "A_Pa_s" : name;
    fp.value = p["value"].get<double>();
    if (p.contains("stderr") && p["stderr"].is_number()) {
      fp.stderr_value = p["stderr"].get<double>();
      fp.has_stderr = true;
    }
    if (p.contains("unit") && p["unit"].is_string()) fp.unit = p["unit"].get<std::string>();
    if (name == "T_ref_C") model.reference_temperature_C = fp.value;
    model.parameters.push_back(std::move(fp));
  }
  if (j.contains("T_ref_C") && j["T_ref_C"].is_number()) {
    model.reference_temperature_C = j["T_ref_C"].get<double>();
  }
  // Optional covariance {names: [...], matrix: [[...]]} of the free parameters (contract names).
  if (j.contains("covariance") && !j["covariance"].is_null()) {
    const json& c = j["covariance"];
    if (!c.is_object() || !c.contains("names") || !c["names"].is_array() || !c.contains("matrix") ||
        !c["matrix"].is_array()) {
      return make_error(ErrorCode::kParse,
                        "{}: key 'covariance' must be {{names: [...], matrix: [[...]]}}",
                        path.string());
    }
    const std::size_t k = c["names"].size();
    for (std::size_t i = 0; i < k; ++i) {
      if (!c["names"][i].is_string()) {
        return make_error(ErrorCode::kParse, "{}: covariance.names[{}] is not a string",
                          path.string(), i);
      }
      std::string name = c["names"][i].get<std::string>();
      if (model.model == fit::Eta0ModelKind::kVft && name == "A") name = "A_Pa_s";
      if (fit::find_parameter(model.parameters, name) == nullptr) {
        return make_error(ErrorCode::kParse,
                          "{}: covariance.names[{}] = '{}' is not one of the parameters",
                          path.string(), i, name);
      }
      model.covariance_names.push_back(std::move(name));
    }
    if (c["matrix"].size() != k) {
      return make_error(ErrorCode::kParse, "{}: covariance.matrix has {} rows; expected {}",
                        path.string(), c["matrix"].size(), k);
    }
    for (std::size_t i = 0; i < k; ++i) {
      const json& row = c["matrix"][i];
      if (!row.is_array() || row.size() != k) {
        return make_error(ErrorCode::kParse, "{}: covariance.matrix[{}] is not a row of {} numbers",
                          path.string(), i, k);
      }
      for (std::size_t jj = 0; jj < k; ++jj) {
        if (!row[jj].is_number()) {
          return make_error(ErrorCode::kParse, "{}: covariance.matrix[{}][{}] is not a number",
                            path.string(), i, jj);
        }
        model.covariance.push_back(row[jj].get<double>());
      }
    }
  }
  auto need = [&](const char* name) -> Status {
    if (fit::find_parameter(model.parameters, name) == nullptr) {
      return make_error(ErrorCode::kParse, "{}: parameters.{} missing for model {}", path.string(),
                        name, fit::eta0_model_name(model.model));
    }
    return Status::ok();
  };
  switch (model.model) {
    case fit::Eta0ModelKind::kArrhenius:
      SHEARREV_RETURN_IF_ERROR(need("eta_ref_Pa_s"));
      SHEARREV_RETURN_IF_ERROR(need("Ea_over_R_K"));
      SHEARREV_RETURN_IF_ERROR(need("T_ref_C"));
      break;
    case fit::Eta0ModelKind::kVft:
      SHEARREV_RETURN_IF_ERROR(need("A_Pa_s"));
      SHEARREV_RETURN_IF_ERROR(need("B_K"));
      SHEARREV_RETURN_IF_ERROR(need("T0_K"));
      break;
    case fit::Eta0ModelKind::kWlf:
      SHEARREV_RETURN_IF_ERROR(need("eta_ref_Pa_s"));
      SHEARREV_RETURN_IF_ERROR(need("C1"));
      SHEARREV_RETURN_IF_ERROR(need("C2_K"));
      SHEARREV_RETURN_IF_ERROR(need("T_ref_C"));
      break;
    case fit::Eta0ModelKind::kCheng:
      SHEARREV_RETURN_IF_ERROR(need("glycerol_mass_fraction"));
      break;
  }
  return model;
}

Eta0Uncertainty eta0_uncertainty(const fit::Eta0Fit* solvent, std::optional<double> eta0_Pa_s,
                                 std::optional<double> eta0_stderr_Pa_s, double temperature_C,
                                 std::vector<std::string>& warnings) {
  if (solvent != nullptr) {
    auto rel = solvent->eta0_relative_stderr_at(temperature_C);
    if (!rel) {
      warnings.push_back(rel.error().message + "; eta_r_stderr without the eta0 part");
      return {0.0, "none"};
    }
    return {*rel, solvent->covariance_names.empty()
                      ? "delta method from the solvent model's parameter stderrs (no covariance "
                        "in the file: correlations ignored)"
                      : "delta method from the solvent model's parameter covariance"};
  }
  if (eta0_Pa_s && eta0_stderr_Pa_s) {
    return {*eta0_stderr_Pa_s / *eta0_Pa_s, "--eta0-stderr / --eta0"};
  }
  return {0.0, "none"};
}

json parameters_json(const std::vector<fit::FittedParameter>& params) {
  json out = json::object();
  for (const auto& p : params) {
    out[p.name] = {{"value", json_number(p.value)},
                   {"stderr", p.has_stderr ? json_number(p.stderr_value) : json(nullptr)},
                   {"unit", p.unit},
                   {"fixed", p.fixed}};
  }
  return out;
}

}  // namespace shearrev::app
