#pragma once
/// The one number formatter of every result file: JSON numbers (null when not finite, since JSON
/// has no NaN) and CSV cells (empty when not finite; `%.10g`, enough for any figure we report and
/// stable across platforms).
#include <nlohmann/json.hpp>
#include <string>

namespace shearrev::results {

/// A number for JSON, or null when it is not finite.
[[nodiscard]] nlohmann::json json_number(double v);
/// A number for CSV: `%.10g`, or "" when it is not finite.
[[nodiscard]] std::string csv_cell(double v);
/// A CSV field quoted when it holds a comma, a quote or a line break (RFC 4180).
[[nodiscard]] std::string csv_field(const std::string& text);

}  // namespace shearrev::results
