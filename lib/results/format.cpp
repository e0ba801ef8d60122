#include "results/format.hpp"

#include <fmt/format.h>

#include <cmath>

namespace shearrev::results {

nlohmann::json json_number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

std::string csv_cell(double v) {
  return std::isfinite(v) ? fmt::format("{:.10g}", v) : std::string();
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

}  // namespace shearrev::results
