// The grid of `shearrev sweep` (see sweep_plan.hpp).
#include "runs/sweep_plan.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/sha256.hpp"

namespace shearrev::runs {
namespace {
using nlohmann::json;

Expected<std::string> label_of(const toml::node& node, const std::string& where) {
  if (const auto* i = node.as_integer()) return fmt::format("{}", i->get());
  if (const auto* f = node.as_floating_point()) {
    if (!std::isfinite(f->get())) {
      return make_error(ErrorCode::kInvalidArgument, "{}: value must be finite", where);
    }
    return fmt::format("{}", f->get());
  }
  if (const auto* b = node.as_boolean()) return std::string(b->get() ? "true" : "false");
  if (const auto* s = node.as_string()) {
    const std::string& v = s->get();
    const bool safe = !v.empty() && v.find_first_not_of(
                                        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklm"
                                        "nopqrstuvwxyz0123456789._+-") == std::string::npos;
    if (!safe || v == "." || v == "..") {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: string \"{}\" cannot name a run directory (use letters, digits and "
                        "._+- only)",
                        where, v);
    }
    return v;
  }
  if (const auto* a = node.as_array()) {
    std::string out;
    for (const auto& el : *a) {
      SHEARREV_ASSIGN_OR_RETURN(std::string l, label_of(el, where));
      out += (out.empty() ? "" : "_") + l;
    }
    if (out.empty()) return make_error(ErrorCode::kInvalidArgument, "{}: empty array", where);
    return out;
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "{}: expected a number, boolean, string or array value", where);
}

json json_of(const toml::node& node) {
  if (const auto* i = node.as_integer()) return i->get();
  if (const auto* f = node.as_floating_point()) return f->get();
  if (const auto* b = node.as_boolean()) return b->get();
  if (const auto* s = node.as_string()) return s->get();
  json out = json::array();
  if (const auto* a = node.as_array()) {
    for (const auto& el : *a) out.push_back(json_of(el));
  }
  return out;
}

}  // namespace

bool is_rate_key(const std::string& key) { return key == "shear_rate" || key == "shear_rates"; }

Expected<SweepPlan> make_sweep_plan(const std::string& path) {
  SweepPlan plan;
  plan.path = path;
  SHEARREV_ASSIGN_OR_RETURN(const toml::table root, parse_toml_file(path));
  const toml::table* sweep = root["sweep"].as_table();
  if (sweep == nullptr) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: no [sweep] table (expected e.g. [sweep] phi = [0.50, 0.51])", path);
  }
  toml::table base = root;
  base.erase("sweep");
  SHEARREV_ASSIGN_OR_RETURN(const SimulationConfig base_config, config_from_table(base, path));
  std::vector<toml::array> toml_values;  // per key, an owned copy of the TOML array
  for (const auto& [k, v] : *sweep) {
    const std::string key(k.str());
    const auto line = v.source().begin.line;
    const auto column = v.source().begin.column;
    if (!base_config.effective.contains(key)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}:{}:{}: unknown key 'sweep.{}' (expected a [simulation] key, see "
                        "data/sim/README.md)",
                        path, line, column, key);
    }
    const toml::array* values = v.as_array();
    if (values == nullptr || values->empty()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}:{}:{}: sweep.{} must be a non-empty array of values", path, line,
                        column, key);
    }
    SweepKey axis;
    axis.key = key;
    for (std::size_t i = 0; i < values->size(); ++i) {
      const toml::node& el = *values->get(i);
      const std::string where = fmt::format("{}:{}:{}: sweep.{}[{}]", path, el.source().begin.line,
                                            el.source().begin.column, key, i);
      SHEARREV_ASSIGN_OR_RETURN(std::string label, label_of(el, where));
      if (std::find(axis.labels.begin(), axis.labels.end(), label) != axis.labels.end()) {
        return make_error(ErrorCode::kInvalidArgument, "{}: value {} is listed twice", where,
                          label);
      }
      axis.labels.push_back(std::move(label));
      axis.values.push_back(json_of(el));
    }
    plan.keys.push_back(std::move(axis));
    toml_values.push_back(*values);
  }
  if (plan.keys.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "{}: the [sweep] table lists no key", path);
  }
  std::size_t total = 1;
  for (const auto& a : plan.keys) total *= a.values.size();
  std::vector<std::size_t> choice(plan.keys.size(), 0);
  for (std::size_t index = 0; index < total; ++index) {
    PlannedRun run;
    run.index = index;
    run.choice = choice;
    toml::table t = base;
    if (!t.contains("simulation")) t.insert("simulation", toml::table{});
    toml::table& sim_table = *t["simulation"].as_table();
    for (std::size_t a = 0; a < plan.keys.size(); ++a) {
      const SweepKey& axis = plan.keys[a];
      const std::string part = axis.key + "=" + axis.labels[choice[a]];
      run.name += (run.name.empty() ? "" : ",") + part;
      if (!is_rate_key(axis.key)) run.group += (run.group.empty() ? "" : ",") + part;
      run.values[axis.key] = axis.values[choice[a]];
      run.overrides.push_back(part);
      sim_table.insert_or_assign(axis.key, *toml_values[a].get(choice[a]));
    }
    auto config = config_from_table(t, path);
    if (config) {
      run.hash = options_sha256(*config);
      run.config = std::move(*config);
    } else {
      run.config_error = config.error().message;
    }
    plan.runs.push_back(std::move(run));
    for (std::size_t a = plan.keys.size(); a-- > 0;) {  // odometer, last key fastest
      if (++choice[a] < plan.keys[a].values.size()) break;
      choice[a] = 0;
    }
  }
  auto hash = sha256_file(path);
  plan.config_sha256 = hash ? *hash : std::string();
  return plan;
}

std::vector<std::size_t> assign_ranks(SweepPlan& plan, int ranks, int rank) {
  std::vector<std::size_t> mine;
  const auto size = static_cast<std::size_t>(std::max(1, ranks));
  for (auto& run : plan.runs) {
    run.rank = static_cast<int>(run.index % size);
    if (run.rank == rank) mine.push_back(run.index);
  }
  return mine;
}

results::SweepRunRecord full_record(const PlannedRun& run, results::SweepRunRecord record) {
  record.name = run.name;
  record.dir = "runs/" + run.name;
  record.values = run.values;
  record.options_sha256 = run.hash;
  record.seed = run.config ? json(run.config->params.seed) : json(nullptr);
  return record;
}

}  // namespace shearrev::runs
