#include "results/flow_fields.hpp"

#include <fmt/format.h>

#include <cmath>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "core/version.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
using nlohmann::json;

std::vector<LeftOutPoints> non_positive_points(const flow::FlowCurve& flagged) {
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
  std::vector<LeftOutPoints> out;
  for (const Kind& k : kinds) {
    LeftOutPoints entry{.quantity = k.quantity, .condition = k.condition};
    if (k.channel != nullptr && !k.channel->empty()) entry.channel = *k.channel;
    for (std::size_t i = 0; i < flagged.points.size(); ++i) {
      if ((flagged.points[i].flags & k.bit) != 0) entry.points.push_back(i);
    }
    if (!entry.points.empty()) out.push_back(std::move(entry));
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> FlowProvenance::input_files() const {
  std::vector<std::pair<std::string, std::string>> out;
  if (!inputs.is_array()) return out;
  for (const json& e : inputs) {
    if (!e.is_object()) continue;
    const auto path = e.find("path");
    const auto hash = e.find("sha256");
    out.emplace_back(path != e.end() && path->is_string() ? path->get<std::string>() : "",
                     hash != e.end() && hash->is_string() ? hash->get<std::string>() : "");
  }
  return out;
}

FlowProvenance flow_provenance(json inputs, json options) {
  return FlowProvenance{
      .tool_version = kVersion, .inputs = std::move(inputs), .options = std::move(options)};
}

namespace detail {
namespace {

template <class P, class F>
void parameter_keys(P& p, F&& f) {
  f("value", p.value), f("unit", p.unit), f("fixed", p.fixed);
}

template <class S, class F>
void solver_keys(S& s, bool brief, F&& f) {
  f("termination", s.termination), f("converged", s.converged), f("iterations", s.iterations);
  f("final_cost", s.final_cost);
  if (!brief) f("initial_cost", s.initial_cost), f("message", s.message);
}

template <class P, class F>
void provenance_keys(P& p, F&& f) {
  f("tool", p.tool), f("tool_version", p.tool_version), f("inputs", p.inputs);
  f("options", p.options);
}

Error wrong(const std::string& where, const json& v, const char* expected) {
  return make_error(ErrorCode::kParse, "{}: {}; expected {}", where,
                    printable_name(v.dump().substr(0, 60)), expected);
}

}  // namespace

json left_out_json(const std::vector<LeftOutPoints>& points) {
  json out = json::array();
  for (const auto& p : points) {
    json e = {{"channel", p.channel ? json(*p.channel) : json(nullptr)},
              {"condition", p.condition},
              {"n_points", p.points.size()},
              {"points", p.points}};
    if (!p.block.empty()) e["block"] = p.block;
    if (!p.quantity.empty()) e["quantity"] = p.quantity;
    out.push_back(std::move(e));
  }
  return out;
}

Status read_left_out(const json& j, const std::string& where, std::vector<LeftOutPoints>& out) {
  out.clear();
  if (!j.is_array()) return wrong(where, j, "an array of {channel, condition, points}");
  for (std::size_t k = 0; k < j.size(); ++k) {
    const std::string at = fmt::format("{}[{}]", where, k);
    LeftOutPoints p;
    json channel;
    SHEARREV_RETURN_IF_ERROR(read_object(j[k], at, p, [&channel](auto& x, auto&& f) {
      f("block", x.block), f("quantity", x.quantity), f("condition", x.condition);
      f("channel", channel);
    }));
    if (channel.is_string()) {
      p.channel = channel.get<std::string>();
    } else if (!channel.is_null()) {
      return wrong(at + ".channel", channel, "a string or null");
    }
    const json& list = j[k].contains("points") ? j[k]["points"] : json::array();
    if (!list.is_array()) return wrong(at + ".points", list, "an array of point indices");
    for (const json& i : list) {
      if (!i.is_number_unsigned()) return wrong(at + ".points", i, "a point index >= 0");
      p.points.push_back(i.get<std::size_t>());
    }
    out.push_back(std::move(p));
  }
  return Status::ok();
}

json parameters_json(const std::vector<fit::FittedParameter>& params, const NameMap& to_file) {
  json out = json::object();
  for (const auto& p : params) {
    json e = write_object(p, [](auto& x, auto&& f) { parameter_keys(x, f); });
    e["stderr"] = p.has_stderr ? json_number(p.stderr_value) : json(nullptr);
    out[to_file ? to_file(p.name) : p.name] = std::move(e);
  }
  return out;
}

Status read_parameters(const json& j, const std::string& where,
                       std::vector<fit::FittedParameter>& out, const NameMap& from_file) {
  out.clear();
  if (!j.is_object()) return wrong(where, j, "an object {name: {value, stderr, unit, fixed}}");
  for (const auto& [name, v] : j.items()) {
    const std::string at = where + "." + name;
    fit::FittedParameter p;
    p.name = from_file ? from_file(name) : name;
    if (!v.is_object() || !v.contains("value") || !v["value"].is_number()) {
      return make_error(ErrorCode::kParse, "{}: no numeric 'value'", at);
    }
    SHEARREV_RETURN_IF_ERROR(
        read_object(v, at, p, [](auto& x, auto&& f) { parameter_keys(x, f); }));
    if (const auto se = v.find("stderr"); se != v.end() && !se->is_null()) {
      if (!se->is_number()) return wrong(at + ".stderr", *se, "a number or null");
      p.stderr_value = se->get<double>();
      p.has_stderr = true;
    }
    out.push_back(std::move(p));
  }
  return Status::ok();
}

json solver_json(const fit::SolverSummary& s, bool brief) {
  return write_object(s, [brief](auto& x, auto&& f) { solver_keys(x, brief, f); });
}

Status read_solver(const json& j, const std::string& where, fit::SolverSummary& s) {
  return read_object(j, where, s, [](auto& x, auto&& f) { solver_keys(x, false, f); });
}

Status read_provenance(const json& j, const std::string& file, std::optional<FlowProvenance>& p) {
  const auto it = j.find("provenance");
  if (it == j.end()) return Status::ok();
  p.emplace();
  return read_object(*it, file + ": provenance", *p,
                     [](auto& x, auto&& f) { provenance_keys(x, f); });
}

Status write_files(const std::filesystem::path& dir,
                   const std::vector<std::pair<std::string, std::string>>& files) {
  SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(dir));
  for (const auto& [name, content] : files) {
    SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / name, content));
  }
  return Status::ok();
}

Expected<json> read_json_file(const std::string& file, const char* what) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(file));
  json j = json::parse(bytes, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return make_error(ErrorCode::kParse, "{}: not a JSON object; expected {}", file, what);
  }
  return j;
}

Status check_schema(const json& j, const std::string& file, const char* schema, bool required) {
  if (!j.is_object()) {
    return make_error(ErrorCode::kParse, "{}: not a JSON object; expected schema '{}'", file,
                      schema);
  }
  const auto it = j.find("schema");
  if (it == j.end() && !required) return Status::ok();
  const std::string text = it != j.end() && it->is_string() ? it->get<std::string>() : "";
  if (text != schema) {
    return make_error(ErrorCode::kParse, "{}: schema '{}'; expected '{}'", file,
                      printable_name(text), schema);
  }
  return Status::ok();
}

}  // namespace detail

json flow_provenance_json(const FlowProvenance& p) {
  return detail::write_object(p, [](auto& x, auto&& f) { detail::provenance_keys(x, f); });
}

}  // namespace shearrev::results
