#pragma once
// Test helper: every key path of a JSON document ("a.b", "list[].c"), the keys of a
// "parameters" object as "*" (their names are the fit's), and nothing below "options" and
// "inputs" (the commands' own provenance, not these files' layout).
#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace shearrev::results::testing {

inline void collect_key_paths(const nlohmann::json& j, const std::string& prefix,
                              std::set<std::string>& out) {
  if (j.is_array()) {
    for (const auto& e : j) collect_key_paths(e, prefix + "[]", out);
    return;
  }
  if (!j.is_object()) return;
  const bool parameters = prefix.size() >= 10 && prefix.ends_with("parameters");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path =
        prefix.empty() ? it.key() : prefix + "." + (parameters ? "*" : it.key());
    out.insert(path);
    if (it.key() == "options" || it.key() == "inputs") continue;
    collect_key_paths(*it, path, out);
  }
}

inline std::set<std::string> key_paths(const nlohmann::json& j) {
  std::set<std::string> out;
  collect_key_paths(j, "", out);
  return out;
}

}  // namespace shearrev::results::testing
