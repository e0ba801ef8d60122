#include "results/flow_inputs.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <array>
#include <charconv>
#include <cmath>
#include <system_error>

#include "core/atomic_file.hpp"
#include "core/sha256.hpp"
#include "flow/master_curve.hpp"
#include "io/readers.hpp"
#include "results/rates_table.hpp"

namespace shearrev::results {
namespace fs = std::filesystem;
using nlohmann::json;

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
    if (looks_like_rates_table(bytes)) {
      SHEARREV_ASSIGN_OR_RETURN(flow::ReversalRatesTable table,
                                parse_rates_table(bytes, path.string()));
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
  datasets.reserve(pending.size());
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

namespace {
/// One block's chosen channels (nullptr for an unused y2), or the first missing channel.
Expected<std::array<const Channel*, 3>> chosen_channels(const std::array<std::string, 3>& names,
                                                        const Block& b, const std::string& path) {
  std::array<const Channel*, 3> cs{};
  for (int k = 0; k < 3; ++k) {
    if (names[k].empty()) continue;
    SHEARREV_ASSIGN_OR_RETURN(cs[k], require_channel(b, names[k], path));
  }
  return cs;
}
}  // namespace

Expected<ChannelStates> read_channel_states(const std::vector<std::string>& paths,
                                            const std::array<std::string, 3>& names, bool strict,
                                            const BlockTemperatures& temperatures) {
  ChannelStates out;
  std::vector<Dataset> datasets;
  for (const auto& path : paths) {
    SHEARREV_ASSIGN_OR_RETURN(Dataset data, io::read_any(path));
    datasets.push_back(std::move(data));
  }
  std::vector<Dataset*> pointers;
  pointers.reserve(datasets.size());
  for (auto& d : datasets) pointers.push_back(&d);
  SHEARREV_RETURN_IF_ERROR(assign_block_temperatures(pointers, temperatures));
  std::vector<flow::ShiftState> blocks;
  std::vector<std::vector<LeftOutPoints>> left_out;
  for (std::size_t file = 0; file < paths.size(); ++file) {
    const std::string& path = paths[file];
    const Dataset& data = datasets[file];
    std::size_t used_blocks = 0;
    std::optional<Error> first_missing;
    for (const auto& b : data.blocks) {
      const auto cs = chosen_channels(names, b, path);
      if (!cs && !first_missing) first_missing = cs.error();
      const auto t = cs ? flow::block_temperature_C(data, b, out.warnings) : std::nullopt;
      if (!cs || !t) {
        out.warnings.push_back(fmt::format("{}: block '{}' {}; skipped", path, b.name,
                                           cs ? "has no temperature" : "lacks a chosen channel"));
        continue;
      }
      ++used_blocks;
      const auto [cx, cy, cy2] = *cs;
      const std::string where = fmt::format("{}: block '{}'", path, b.name);
      auto points = flow::channel_points(fmt::format("{}: {}", path, b.name), *t, *cx, *cy, cy2);
      if (!points) return points.error().with_context(where);
      std::vector<LeftOutPoints> left;
      std::vector<std::string> parts;
      std::size_t first = cx->samples.size();
      const Channel* first_channel = nullptr;
      for (const auto& l : points->left_out) {
        parts.push_back(fmt::format("'{}' at {}", l.channel, l.points.size()));
        left.push_back({.block = b.name,
                        .channel = l.channel,
                        .condition = "<= 0 or not finite",
                        .points = l.points});
        for (const Channel* c : *cs) {
          if (c != nullptr && c->name == l.channel && l.points.front() < first) {
            first = l.points.front(), first_channel = c;
          }
        }
      }
      if (strict && first_channel != nullptr) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: channel '{}' sample {} is {}; a log-log master curve needs finite "
                          "values > 0 (--strict makes such points an error; without it they are "
                          "left out with a warning)",
                          where, first_channel->name, first, first_channel->samples[first]);
      }
      if (points->n_left_out > 0) {
        out.warnings.push_back(fmt::format(
            "{}: {} of {} points left out of the log-log fit, a value <= 0 or not finite: {} "
            "(--strict makes this an error)",
            where, points->n_left_out, cx->samples.size(), fmt::join(parts, ", ")));
      }
      blocks.push_back(std::move(points->state));
      left_out.push_back(std::move(left));
    }
    if (used_blocks == 0) {
      if (first_missing) return *first_missing;
      return make_error(ErrorCode::kNotFound,
                        "{}: no block with a temperature (from a temperature channel, the "
                        "metadata, or the block name); expected at least one state",
                        path);
    }
    SHEARREV_ASSIGN_OR_RETURN(const std::string hash, sha256_file(path));
    out.inputs.push_back({{"path", path}, {"sha256", hash}, {"format", data.format}});
  }
  std::vector<std::size_t> into;
  out.states = flow::merge_same_temperature(blocks, 0.5, &into);
  out.left_out.resize(out.states.size());
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    for (auto& l : left_out[k]) out.left_out[into[k]].push_back(std::move(l));
  }
  return out;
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

Expected<fit::SimulatedFlowCurve> read_simulated_flow_curve(const std::string& path) {
  SHEARREV_ASSIGN_OR_RETURN(const Dataset data, io::read_any(path));
  if (data.blocks.empty()) {
    return make_error(ErrorCode::kParse, "{}: no table; expected columns stress_reduced,eta_r",
                      path);
  }
  const Block& b = data.blocks.front();
  fit::SimulatedFlowCurve sim;
  SHEARREV_ASSIGN_OR_RETURN(const Channel* s, require_channel(b, "stress_reduced", path));
  SHEARREV_ASSIGN_OR_RETURN(const Channel* e, require_channel(b, "eta_r", path));
  sim.stress_reduced = s->samples;
  sim.eta_r = e->samples;
  if (const Channel* se = b.find_channel("eta_r_stderr")) sim.eta_r_stderr = se->samples;
  if (const Channel* h = b.find_channel("eta_hydro")) sim.eta_hydro = h->samples;
  if (const Channel* c = b.find_channel("eta_contact")) sim.eta_contact = c->samples;
  if (auto st = sim.validate(); !st) return st.error().with_context(path);
  return sim;
}

Expected<RelativeState> relative_state(const flow::FlowCurve& state,
                                       const flow::FlagOptions& flag_options, bool strict,
                                       const SolventViscosity& solvent, bool require_temperature,
                                       std::vector<std::string>& warnings) {
  SHEARREV_ASSIGN_OR_RETURN(const flow::FlaggedCurve flagged,
                            flow::flag_points(state, flag_options));
  if (strict) SHEARREV_RETURN_IF_ERROR(strict_check(flagged));
  for (const auto& w : flagged.summary.warnings) warnings.push_back(w);
  RelativeState out;
  out.non_positive = non_positive_points(flagged.curve);
  const auto t = flagged.curve.resolved_temperature_C();
  if (!t && (require_temperature || solvent.model != nullptr)) return t.error();
  out.temperature_C = t ? *t : flow::kNaN;
  double eta0 = solvent.eta0_Pa_s.value_or(0.0);
  out.eta0_source = fmt::format("--eta0 {} Pa s", eta0);
  if (solvent.model != nullptr) {
    auto e = solvent.model->eta0_at(*t);
    if (!e) return e.error().with_context(solvent.model_path).with_context(state.label);
    eta0 = *e;
    out.eta0_source =
        fmt::format("{} model of {} at {} C", fit::eta0_model_name(solvent.model->model),
                    solvent.model_path, *t);
  }
  out.uncertainty = eta0_uncertainty(solvent.model, solvent.eta0_Pa_s, solvent.eta0_stderr_Pa_s,
                                     out.temperature_C, warnings);
  SHEARREV_ASSIGN_OR_RETURN(
      out.curve, flow::relative_viscosity(flagged.curve, eta0, out.uncertainty.relative_stderr));
  return out;
}

Expected<std::vector<RelativeState>> relative_states(const FlowInputs& inputs,
                                                     flow::ReversalComponent component,
                                                     const flow::FlagOptions& flag_options,
                                                     bool strict, const SolventViscosity& solvent,
                                                     std::vector<std::string>& warnings) {
  std::vector<RelativeState> out;
  for (const auto& c : flow::merge_same_temperature(inputs.curves, 0.5)) {
    SHEARREV_ASSIGN_OR_RETURN(RelativeState s,
                              relative_state(c, flag_options, strict, solvent, false, warnings));
    out.push_back(std::move(s));
  }
  for (const auto& table : inputs.rates) {
    SHEARREV_ASSIGN_OR_RETURN(auto curves, flow::reversal_relative_curves(table, component, 0.5));
    for (auto& c : curves) {
      const std::size_t flagged = c.size() - c.usable_count();
      if (flagged > 0 && strict) {
        return make_error(
            ErrorCode::kInvalidArgument,
            "{}: {} of {} rows with a non-positive or non-finite value; --strict makes this an "
            "error (without it they are left out with a warning)",
            c.label, flagged, c.size());
      }
      if (flagged > 0) {
        warnings.push_back(
            fmt::format("{}: {} of {} rows with a non-positive or non-finite "
                        "value flagged",
                        c.label, flagged, c.size()));
      }
      RelativeState s{.uncertainty = {0.0, "none"},
                      .eta0_source = fmt::format("eta0 per row of {}", table.path),
                      .temperature_C = c.temperature_C};
      s.curve = std::move(c);
      out.push_back(std::move(s));
    }
  }
  return out;
}

}  // namespace shearrev::results
