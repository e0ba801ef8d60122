#include "flow/rates_source.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <numeric>
#include <optional>

namespace shearrev::flow {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

struct Record {
  std::size_t line = 0;  // 1-based line where the record starts
  std::vector<std::string> fields;
};

/// RFC 4180 records: comma-separated, fields optionally in double quotes (a quote inside is
/// doubled; a quoted field may hold commas and newlines). Blank lines are skipped.
Expected<std::vector<Record>> split_records(std::string_view bytes, std::string_view file) {
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xEF &&
      static_cast<unsigned char>(bytes[1]) == 0xBB &&
      static_cast<unsigned char>(bytes[2]) == 0xBF) {
    bytes.remove_prefix(3);
  }
  std::vector<Record> records;
  Record current;
  std::string field;
  bool in_quotes = false;
  bool field_was_quoted = false;
  std::size_t line = 1;
  current.line = 1;
  auto end_field = [&] {
    current.fields.push_back(field_was_quoted ? field : std::string(trim(field)));
    field.clear();
    field_was_quoted = false;
  };
  auto end_record = [&] {
    end_field();
    const bool blank = current.fields.size() == 1 && current.fields[0].empty();
    if (!blank) records.push_back(std::move(current));
    current = Record{};
  };
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    const char c = bytes[i];
    if (in_quotes) {
      if (c == '"') {
        if (i + 1 < bytes.size() && bytes[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          in_quotes = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"' && trim(field).empty()) {
      field.clear();
      in_quotes = true;
      field_was_quoted = true;
    } else if (c == ',') {
      end_field();
    } else if (c == '\n') {
      end_record();
      ++line;
      current.line = line;
    } else if (c != '\r') {
      field += c;
    }
  }
  if (in_quotes) {
    return make_error(ErrorCode::kParse, "{}:{}: a quoted field is not closed; expected '\"'", file,
                      current.line);
  }
  if (!field.empty() || !current.fields.empty()) end_record();
  return records;
}

/// A cell as a double: "" (and "nan") = NaN, else a full decimal number.
Expected<double> parse_cell(const std::string& cell, std::string_view file, std::size_t line,
                            std::string_view column) {
  if (cell.empty()) return kNaN;
  const std::string l = lower(cell);
  if (l == "nan" || l == "null") return kNaN;
  double v = 0.0;
  const char* begin = cell.data();
  const char* end = cell.data() + cell.size();
  if (*begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, v);
  if (ec != std::errc() || ptr != end) {
    return make_error(ErrorCode::kParse, "{}:{}: column '{}': '{}' is not a number", file, line,
                      column, cell);
  }
  return v;
}

constexpr std::array<const char*, 11> kColumns = {
    "input",        "temperature_C", "eta0_Pa_s",      "shear_rate_1_per_s",
    "n_reversals",  "eta_inf",       "eta_inf_stderr", "eta_H",
    "eta_H_stderr", "eta_C",         "eta_C_stderr"};

/// Row indices grouped by temperature (within tolerance of the group's first row), groups in
/// order of first appearance; rows without a temperature form the last group.
std::vector<std::vector<std::size_t>> temperature_groups(const ReversalRatesTable& table,
                                                         double tolerance_K) {
  std::vector<std::vector<std::size_t>> groups;
  std::vector<double> group_t;
  std::vector<std::size_t> no_temperature;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const double t = table.rows[i].temperature_C;
    if (!std::isfinite(t)) {
      no_temperature.push_back(i);
      continue;
    }
    bool placed = false;
    for (std::size_t g = 0; g < groups.size() && !placed; ++g) {
      if (std::abs(group_t[g] - t) <= tolerance_K) {
        groups[g].push_back(i);
        placed = true;
      }
    }
    if (!placed) {
      groups.push_back({i});
      group_t.push_back(t);
    }
  }
  if (!no_temperature.empty()) groups.push_back(std::move(no_temperature));
  for (auto& g : groups) {
    std::stable_sort(g.begin(), g.end(), [&](std::size_t a, std::size_t b) {
      return table.rows[a].shear_rate_1_per_s < table.rows[b].shear_rate_1_per_s;
    });
  }
  return groups;
}

double mean_temperature(const ReversalRatesTable& table, const std::vector<std::size_t>& group) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i : group) {
    if (std::isfinite(table.rows[i].temperature_C)) {
      sum += table.rows[i].temperature_C;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

std::string state_label(const ReversalRatesTable& table, double temperature_C,
                        ReversalComponent component) {
  const std::string t =
      std::isfinite(temperature_C) ? fmt::format("{:g} C", temperature_C) : "no temperature";
  return fmt::format("{} {} eta_{}", table.path, t, reversal_component_name(component));
}

}  // namespace

std::string_view reversal_component_name(ReversalComponent component) {
  switch (component) {
    case ReversalComponent::kSteady:
      return "inf";
    case ReversalComponent::kHydrodynamic:
      return "H";
    case ReversalComponent::kContact:
      return "C";
  }
  return "inf";
}

Expected<ReversalComponent> parse_reversal_component(std::string_view name) {
  const std::string n = lower(name);
  if (n == "inf" || n == "steady" || n == "eta_inf") return ReversalComponent::kSteady;
  if (n == "h" || n == "hydro" || n == "hydrodynamic" || n == "eta_h") {
    return ReversalComponent::kHydrodynamic;
  }
  if (n == "c" || n == "contact" || n == "eta_c") return ReversalComponent::kContact;
  return make_error(ErrorCode::kInvalidArgument,
                    "reversal component '{}' unknown; expected inf, H or C", name);
}

double ReversalRate::value(ReversalComponent component) const {
  switch (component) {
    case ReversalComponent::kSteady:
      return eta_inf;
    case ReversalComponent::kHydrodynamic:
      return eta_H;
    case ReversalComponent::kContact:
      return eta_C;
  }
  return kNaN;
}

double ReversalRate::stderr_of(ReversalComponent component) const {
  switch (component) {
    case ReversalComponent::kSteady:
      return eta_inf_stderr;
    case ReversalComponent::kHydrodynamic:
      return eta_H_stderr;
    case ReversalComponent::kContact:
      return eta_C_stderr;
  }
  return kNaN;
}

double ReversalRate::steady_stress_Pa() const { return eta_inf * eta0_Pa_s * shear_rate_1_per_s; }

bool looks_like_reversal_rates(std::string_view bytes) {
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xEF) bytes.remove_prefix(3);
  const std::string_view first = bytes.substr(0, bytes.find('\n'));
  return first.substr(0, 6) == "input," && first.find("eta_inf") != std::string_view::npos &&
         first.find("shear_rate_1_per_s") != std::string_view::npos;
}

Expected<ReversalRatesTable> parse_reversal_rates(std::string_view bytes,
                                                  std::string_view file_name) {
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<Record> records, split_records(bytes, file_name));
  if (records.empty()) {
    return make_error(ErrorCode::kParse, "{}: empty; expected a rates.csv header line ({}, ...)",
                      file_name, kColumns[0]);
  }
  const Record& header = records.front();
  std::array<std::size_t, kColumns.size()> index{};
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    const auto it = std::find(header.fields.begin(), header.fields.end(), kColumns[k]);
    if (it == header.fields.end()) {
      std::string have;
      for (const auto& f : header.fields) have += (have.empty() ? "" : ", ") + f;
      return make_error(ErrorCode::kNotFound,
                        "{}:{}: column '{}' not found; the header has: {} (expected the "
                        "rates.csv of `shearrev reversal`)",
                        file_name, header.line, kColumns[k], have);
    }
    index[k] = static_cast<std::size_t>(it - header.fields.begin());
  }
  ReversalRatesTable table;
  table.path = std::string(file_name);
  for (std::size_t r = 1; r < records.size(); ++r) {
    const Record& rec = records[r];
    if (rec.fields.size() != header.fields.size()) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: row has {} fields but the header (line {}) has {}; expected {} "
                        "comma-separated fields",
                        file_name, rec.line, rec.fields.size(), header.line, header.fields.size(),
                        header.fields.size());
    }
    ReversalRate row;
    row.line = rec.line;
    row.input = rec.fields[index[0]];
    std::array<double, kColumns.size()> v{};
    for (std::size_t k = 1; k < kColumns.size(); ++k) {
      SHEARREV_ASSIGN_OR_RETURN(v[k],
                                parse_cell(rec.fields[index[k]], file_name, rec.line, kColumns[k]));
    }
    row.temperature_C = v[1];
    row.eta0_Pa_s = v[2];
    row.shear_rate_1_per_s = v[3];
    if (!(std::isfinite(v[4]) && v[4] >= 0.0 && v[4] == std::floor(v[4]))) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: column 'n_reversals': '{}' is not a count; expected an integer "
                        ">= 0",
                        file_name, rec.line, rec.fields[index[4]]);
    }
    row.n_reversals = static_cast<std::size_t>(v[4]);
    row.eta_inf = v[5];
    row.eta_inf_stderr = v[6];
    row.eta_H = v[7];
    row.eta_H_stderr = v[8];
    row.eta_C = v[9];
    row.eta_C_stderr = v[10];
    table.rows.push_back(std::move(row));
  }
  return table;
}

Expected<std::vector<FlowCurve>> reversal_flow_curves(const ReversalRatesTable& table,
                                                      ReversalComponent component,
                                                      double tolerance_K) {
  if (table.rows.empty()) {
    return make_error(ErrorCode::kNotFound,
                      "{}: no rows after the header; expected one row per "
                      "analysed input",
                      table.path);
  }
  std::vector<FlowCurve> curves;
  for (const auto& group : temperature_groups(table, tolerance_K)) {
    FlowCurve curve;
    curve.temperature_C = mean_temperature(table, group);
    curve.label = state_label(table, curve.temperature_C, component);
    for (std::size_t i : group) {
      const ReversalRate& row = table.rows[i];
      FlowPoint p;
      p.stress_Pa = row.steady_stress_Pa();
      p.shear_rate_1_per_s = row.shear_rate_1_per_s;
      p.viscosity_Pa_s = row.value(component) * row.eta0_Pa_s;
      p.viscosity_stderr_Pa_s = row.stderr_of(component) * row.eta0_Pa_s;
      p.temperature_C = row.temperature_C;
      curve.points.push_back(p);
    }
    curves.push_back(std::move(curve));
  }
  return curves;
}

Expected<std::vector<RelativeViscosityCurve>> reversal_relative_curves(
    const ReversalRatesTable& table, ReversalComponent component, double tolerance_K) {
  if (table.rows.empty()) {
    return make_error(ErrorCode::kNotFound,
                      "{}: no rows after the header; expected one row per "
                      "analysed input",
                      table.path);
  }
  std::vector<RelativeViscosityCurve> curves;
  for (const auto& group : temperature_groups(table, tolerance_K)) {
    RelativeViscosityCurve curve;
    curve.temperature_C = mean_temperature(table, group);
    curve.label = state_label(table, curve.temperature_C, component);
    double eta0_sum = 0.0;
    std::size_t eta0_n = 0;
    for (std::size_t i : group) {
      const ReversalRate& row = table.rows[i];
      const double sigma = row.steady_stress_Pa();
      const double eta_r = row.value(component);
      std::uint32_t flags = 0;
      if (!std::isfinite(sigma) || !std::isfinite(eta_r)) flags |= kFlagNotFinite;
      if (sigma <= 0.0) flags |= kFlagNonPositiveStress;
      if (eta_r <= 0.0) flags |= kFlagNonPositiveViscosity;
      if (row.shear_rate_1_per_s <= 0.0) flags |= kFlagNonPositiveShearRate;
      curve.stress_Pa.push_back(sigma);
      curve.relative_viscosity.push_back(eta_r);
      curve.relative_viscosity_stderr.push_back(row.stderr_of(component));
      curve.flags.push_back(flags);
      if (std::isfinite(row.eta0_Pa_s) && row.eta0_Pa_s > 0.0) {
        eta0_sum += row.eta0_Pa_s;
        ++eta0_n;
      }
    }
    curve.eta0_Pa_s = eta0_n > 0 ? eta0_sum / static_cast<double>(eta0_n) : kNaN;
    curves.push_back(std::move(curve));
  }
  return curves;
}

}  // namespace shearrev::flow
