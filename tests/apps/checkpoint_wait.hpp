#pragma once
/// Waiting for a simulator checkpoint (restart.h5) in fault tests: a process is killed or
/// signalled when its checkpoint file shows the wanted progress, never after a fixed time.
#include <chrono>
#include <filesystem>
#include <thread>
#include <vector>

#include "apps/run_command.hpp"
#include "io/readers.hpp"

namespace shearrev::testing {

/// The progress recorded in a checkpoint file: the fraction of the planned strain, or -1 while
/// the file is absent or unreadable; `complete` is set from it.
inline double checkpoint_fraction(const std::filesystem::path& file, bool* complete = nullptr) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return -1.0;
  auto ds = io::read_any(file);
  if (!ds) return -1.0;
  if (complete != nullptr) *complete = ds->properties.get("checkpoint_complete") == "1";
  return ds->properties.get_number("checkpoint_fraction").value_or(-1.0);
}

/// Polls `files` until one holds an unfinished checkpoint at >= `fraction`; false when the
/// process ended first (or after 10 minutes).
inline bool wait_for_checkpoint(Background& process,
                                const std::vector<std::filesystem::path>& files, double fraction) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(10);
  while (std::chrono::steady_clock::now() < deadline) {
    for (const auto& file : files) {
      bool complete = false;
      if (checkpoint_fraction(file, &complete) >= fraction && !complete) return true;
    }
    if (!process.running()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

/// The checkpoint files of the runs of a sweep over seed = [1, 2] in `out`.
inline std::vector<std::filesystem::path> seed_sweep_checkpoints(const std::filesystem::path& out) {
  return {out / "runs" / ".seed=1.partial" / "restart.h5",
          out / "runs" / ".seed=2.partial" / "restart.h5"};
}

}  // namespace shearrev::testing
