#pragma once
// Test helpers: the first line of a CSV file, and every key path of a JSON document ("a.b",
// "list[].c"), the keys of a "parameters" object as "*" (their names are the fit's), and nothing
// below "options" and "inputs" (the commands' own provenance, not these files' layout).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "core/atomic_file.hpp"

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

/// The first line of a written CSV file (its header: the column contract).
inline std::string header(const std::filesystem::path& file) {
  const std::string text = read_file_bytes(file).value();
  return text.substr(0, text.find('\n'));
}

}  // namespace shearrev::results::testing
