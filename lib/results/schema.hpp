#pragma once
/// The "schema" key every JSON result file carries (summary.json, comparison.json, sweep.json)
/// and the schemas this version reads, for telling a result directory's kind.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace shearrev::results {

inline constexpr const char* kSchemaKey = "schema";

/// j["schema"], or "" when j is not an object or has no string there.
[[nodiscard]] std::string schema_of(const nlohmann::json& j);
/// Every schema a reader in lib/results reads: reversal, mastercurve, eta0, onset, simulation,
/// comparison, sweep (in that order).
[[nodiscard]] const std::vector<std::string>& known_schemas();

}  // namespace shearrev::results
