#pragma once
// Paths the tests use. Real instrument files live in shared/data/formats (outside the repo);
// on a machine without shared/, tests that need them skip, unless SHEARREV_REQUIRE_SHARED=1
// (set by CI), in which case they fail. The shared/ folder is ../shared beside the source tree
// (CMake cache variable SHEARREV_SHARED_DIR), or the environment variable SHEARREV_SHARED_DIR
// when it is set when the tests run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace shearrev::testing {
inline std::filesystem::path source_dir() { return SHEARREV_SOURCE_DIR; }
inline std::filesystem::path fixtures_dir() { return SHEARREV_FIXTURES_DIR; }
inline std::filesystem::path shearrev_binary() { return SHEARREV_BINARY; }
inline std::filesystem::path shared_formats_dir() {
  const char* env = std::getenv("SHEARREV_SHARED_DIR");
  const std::filesystem::path shared =
      env != nullptr && *env != '\0' ? std::filesystem::path(env) : SHEARREV_SHARED_DIR;
  return shared / "data" / "formats";
}
/// A fresh empty directory under the build tree's temp area for one test.
inline std::filesystem::path scratch_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() /
             ("shearrev_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}
}  // namespace shearrev::testing

/// Skips (or fails under CI) when shared/data/formats is not present.
#define SHEARREV_REQUIRE_SHARED_FILE(path)                      \
  do {                                                          \
    if (!std::filesystem::exists(path)) {                       \
      const char* req = std::getenv("SHEARREV_REQUIRE_SHARED"); \
      if (req != nullptr && std::string(req) == "1") {          \
        FAIL() << "required shared file missing: " << (path);   \
      }                                                         \
      GTEST_SKIP() << "shared file not present: " << (path);    \
    }                                                           \
  } while (false)
