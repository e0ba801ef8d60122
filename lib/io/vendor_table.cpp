#include "io/vendor_table.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "core/units.hpp"
#include "io/text_common.hpp"

namespace shearrev::io::detail {

VendorTable::VendorTable(std::string_view file_name, std::vector<std::string> names,
                         std::vector<std::string> units, std::size_t header_line)
    : file_(file_name),
      names_(std::move(names)),
      units_(std::move(units)),
      header_line_(header_line) {
  units_.resize(names_.size());
  make_unique_names(names_);
  kinds_.assign(names_.size(), Kind::kUndecided);
  // A column whose unit is a known physical unit is numeric by declaration, so a bad first
  // value is reported instead of turning the column into text.
  for (std::size_t k = 0; k < names_.size(); ++k) {
    const auto conversion = parse_unit(units_[k]);
    if (conversion && conversion->quantity != Quantity::kNone) kinds_[k] = Kind::kNumber;
  }
  values_.resize(names_.size());
  text_.resize(names_.size());
}

Status VendorTable::add_row(const std::vector<std::string_view>& fields, std::size_t line,
                            bool decimal_comma, bool allow_short) {
  const std::size_t n = names_.size();
  if (fields.size() < n && allow_short && !fields.empty()) {
    ++short_rows_;
    most_missing_ = std::max(most_missing_, n - fields.size());
  } else if (fields.size() < n) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: row has {} fields but the header (line {}) has {} columns; "
                      "expected {} fields",
                      file_, line, fields.size(), header_line_, n, n);
  }
  for (std::size_t k = n; k < fields.size(); ++k) {
    if (!trim(fields[k]).empty()) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: row has {} fields but the header (line {}) has {} columns; "
                        "expected {} fields",
                        file_, line, fields.size(), header_line_, n, n);
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::string_view field = k < fields.size() ? trim(fields[k]) : std::string_view();
    if (kinds_[k] == Kind::kText) {
      auto& seen = text_[k];
      if (!field.empty() && seen.size() < kMaxTextValues &&
          std::find(seen.begin(), seen.end(), field) == seen.end()) {
        seen.emplace_back(field);
      }
      continue;
    }
    double value = std::numeric_limits<double>::quiet_NaN();
    if (!field.empty()) {
      const NumberStatus status = parse_number(field, decimal_comma, value);
      if (status != NumberStatus::kOk) {
        if (kinds_[k] == Kind::kNumber || status != NumberStatus::kNotANumber) {
          return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}'): '{}' is {}", file_, line,
                            k + 1, printable(names_[k]), printable(field), describe(status));
        }
        // The first non-empty value is text: a text column (earlier cells were all empty).
        kinds_[k] = Kind::kText;
        values_[k].clear();
        values_[k].shrink_to_fit();
        text_[k].emplace_back(field);
        continue;
      }
      kinds_[k] = Kind::kNumber;
    }
    values_[k].push_back(value);
  }
  ++rows_;
  return Status::ok();
}

namespace {
bool equals_ignoring_case(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}
}  // namespace

void VendorTable::finish(Block& block, const ReadOptions& options,
                         std::span<const std::string_view> time_candidates) {
  // The time column: the first candidate that is numeric and in seconds once converted.
  std::size_t time_column = names_.size();
  for (std::string_view candidate : time_candidates) {
    for (std::size_t k = 0; k < names_.size() && time_column == names_.size(); ++k) {
      if (kinds_[k] == Kind::kText || !equals_ignoring_case(names_[k], candidate)) continue;
      Channel probe;
      probe.unit = units_[k];
      convert_channel_to_si(probe);
      if (probe.unit == "s") time_column = k;
    }
    if (time_column != names_.size()) break;
  }
  bool any_wanted = false;
  for (std::size_t k = 0; k < names_.size(); ++k) {
    any_wanted =
        any_wanted || (kinds_[k] != Kind::kText && k != time_column && options.wants(names_[k]));
  }
  std::string text_columns;
  for (std::size_t k = 0; k < names_.size(); ++k) {
    if (kinds_[k] == Kind::kText) {
      if (!text_columns.empty()) text_columns += ", ";
      text_columns += names_[k];
      std::string joined;
      for (const auto& v : text_[k]) {
        if (!joined.empty()) joined += "; ";
        joined += v;
      }
      block.properties.set("text:" + names_[k], joined);
      continue;
    }
    Channel channel;
    channel.name = names_[k];
    channel.unit = units_[k];
    channel.count = rows_;
    const bool wanted = options.wants(names_[k]) || (k == time_column && any_wanted);
    if (!options.metadata_only && wanted) {
      channel.samples = std::move(values_[k]);
      channel.decoded = true;
    }
    if (time_column != names_.size() && k != time_column)
      channel.time_channel = names_[time_column];
    convert_channel_to_si(channel);
    block.channels.push_back(std::move(channel));
  }
  if (!text_columns.empty()) block.properties.set("text_columns", text_columns);
  if (time_column != names_.size()) block.properties.set("time_channel", names_[time_column]);
}

Status set_property(Properties& properties, std::string key, std::string value,
                    std::string_view file_name, std::size_t line) {
  if (properties.size() >= kMaxVendorProperties && !properties.contains(key)) {
    return make_error(ErrorCode::kUnsupported,
                      "{}:{}: more than {} key/value lines in one section; expected at most {}",
                      file_name, line, kMaxVendorProperties, kMaxVendorProperties);
  }
  properties.set(std::move(key), std::move(value));
  return Status::ok();
}

std::vector<std::string_view> split_views(std::string_view line, char separator) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t at = line.find(separator, start);
    if (at == std::string_view::npos) {
      out.push_back(line.substr(start));
      break;
    }
    out.push_back(line.substr(start, at - start));
    start = at + 1;
  }
  return out;
}

}  // namespace shearrev::io::detail
