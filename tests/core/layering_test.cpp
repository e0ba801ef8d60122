// Enforces the dependency map of ARCHITECTURE.md on the #include lines of lib/. If this test
// fails, either the include is wrong or ARCHITECTURE.md and this table must change together.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>

#include "test_paths.hpp"

namespace {
namespace fs = std::filesystem;

// module -> modules it may include (itself always allowed).
const std::map<std::string, std::set<std::string>> kAllowed = {
    {"core", {}},
    {"signal", {"core"}},
    {"io", {"core"}},
    {"calibration", {"core", "signal"}},
    {"reversal", {"core", "signal", "calibration"}},
    {"flow", {"core", "signal", "calibration", "reversal"}},
    {"fit", {"core", "signal", "flow"}},
    {"sim", {"core", "signal"}},
    {"report", {"core", "io", "results"}},
    {"results", {"core", "calibration", "reversal", "signal", "flow", "fit", "sim"}},
};

// third-party header prefix -> the only modules that may include it.
const std::map<std::string, std::set<std::string>> kThirdParty = {
    {"hdf5.h", {"io"}},   {"H5", {"io"}}, {"ceres/", {"fit"}},    {"toml++/", {"calibration"}},
    {"cholmod", {"sim"}}, {"CLI/", {}},   {"plplot", {"report"}},
};

TEST(Layering, EveryIncludeInLibFollowsTheArchitectureMap) {
  const fs::path lib = shearrev::testing::source_dir() / "lib";
  const std::regex include_re(R"(^\s*#\s*include\s*[<"]([^>"]+)[>"])");
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(lib)) {
    if (!entry.is_regular_file()) continue;
    const auto ext = entry.path().extension();
    if (ext != ".hpp" && ext != ".cpp") continue;
    const std::string module = fs::relative(entry.path(), lib).begin()->string();
    ASSERT_TRUE(kAllowed.count(module))
        << "module '" << module << "' is not in ARCHITECTURE.md's map: " << entry.path();
    ++files;
    std::ifstream in(entry.path());
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      std::smatch m;
      if (!std::regex_search(line, m, include_re)) continue;
      const std::string target = m[1];
      const auto slash = target.find('/');
      if (slash != std::string::npos) {
        const std::string dep = target.substr(0, slash);
        if (kAllowed.count(dep) && dep != module) {
          EXPECT_TRUE(kAllowed.at(module).count(dep))
              << entry.path() << ":" << line_no << ": module '" << module << "' includes '"
              << target << "' but may not depend on '" << dep << "'";
        }
      }
      for (const auto& [prefix, owners] : kThirdParty) {
        if (target.rfind(prefix, 0) == 0) {
          EXPECT_TRUE(owners.count(module))
              << entry.path() << ":" << line_no << ": '" << target
              << "' may only be included by: " << ::testing::PrintToString(owners);
        }
      }
    }
  }
  EXPECT_GT(files, 5);
}

// The front ends (ARCHITECTURE.md): they call the library and may use every module, but the
// heavy third-party libraries stay behind their modules (no HDF5, Ceres, CHOLMOD or PLplot
// calls in apps/), toml++ only where the simulate configuration is read or written (sim_config,
// the sweep's grid, the Python simulate's dict -> TOML), MPI only in the sweep, CLI11 only in the
// command-line program, pybind11 only in the Python module, and the Python module without
// `report` (it draws nothing).
TEST(Layering, TheFrontEndsKeepTheThirdPartyLibrariesWhereTheMapSays) {
  const fs::path apps = shearrev::testing::source_dir() / "apps";
  const std::regex include_re(R"(^\s*#\s*include\s*[<"]([^>"]+)[>"])");
  // header prefix -> the files (relative to apps/, without extension) that may include it;
  // an empty set: none.
  const std::map<std::string, std::set<std::string>> only_in = {
      {"hdf5.h", {}},
      {"H5", {}},
      {"ceres/", {}},
      {"cholmod", {}},
      {"plplot", {}},
      {"toml++/", {"shearrev/sim_config", "shearrev/cmd_sweep", "python/py_sim"}},
      {"mpi.h", {"shearrev/cmd_sweep"}},
  };
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(apps)) {
    if (!entry.is_regular_file()) continue;
    const auto ext = entry.path().extension();
    if (ext != ".hpp" && ext != ".cpp") continue;
    const fs::path rel = fs::relative(entry.path(), apps);
    const std::string front_end = rel.begin()->string();  // "shearrev" or "python"
    const std::string stem = (rel.parent_path() / rel.stem()).generic_string();
    ++files;
    std::ifstream in(entry.path());
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      std::smatch m;
      if (!std::regex_search(line, m, include_re)) continue;
      const std::string target = m[1];
      const std::string where = entry.path().string() + ":" + std::to_string(line_no) + ": ";
      for (const auto& [prefix, owners] : only_in) {
        if (target.rfind(prefix, 0) == 0) {
          EXPECT_TRUE(owners.count(stem))
              << where << "'" << target
              << "' may only be included by: " << ::testing::PrintToString(owners);
        }
      }
      if (target.rfind("CLI/", 0) == 0) {
        EXPECT_EQ(front_end, "shearrev") << where << "CLI11 belongs to the command-line program";
      }
      if (target.rfind("pybind11", 0) == 0) {
        EXPECT_EQ(front_end, "python") << where << "pybind11 belongs to the Python module";
      }
      if (front_end == "python") {
        EXPECT_NE(target.rfind("report/", 0), 0u) << where << "the Python module draws nothing";
      }
    }
  }
  EXPECT_GT(files, 20);
}
}  // namespace
