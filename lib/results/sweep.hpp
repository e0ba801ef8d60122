#pragma once
/// `shearrev sweep`: its run records and its summary (a contract: keys keep their names).
///   DIR/sweep.json            schema shearrev.sweep.v1: tool_version, config, config_sha256,
///       keys[] {key, values}, ranks, threads_per_rank, counts {runs, ok, skipped, failed,
///       missing, interrupted, resumed}, runs[] (SweepRunRecord), tables {csv, hdf5}, warnings
///   DIR/runs/<name>/run.json  schema shearrev.sweep_run.v1: a finished run's record plus
///       tool_version, config and resolved_config (the restart key is options_sha256)
/// The records are also what a rank reports to rank 0 (rank-N.done.json, an array of them).
/// Read by the sweep itself (restart, the gather), by `compare` (the runs of a sweep) and by the
/// report.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace shearrev::results {

inline constexpr const char* kSweepSchema = "shearrev.sweep.v1";
inline constexpr const char* kSweepRunSchema = "shearrev.sweep_run.v1";

/// One run of a sweep.
struct SweepRunRecord {
  std::string name;  ///< "key=label,key=label" (the run's directory name)
  std::string dir;   ///< "runs/<name>", relative to the sweep directory
  /// The run's value of every swept key, as the sweep file gives it (a number, string or
  /// boolean; TOML's types, so kept as JSON values).
  nlohmann::json values = nlohmann::json::object();
  std::string status = "missing";      ///< ok | failed | skipped | missing | interrupted
  std::string error;                   ///< why it failed; empty otherwise
  std::string options_sha256;          ///< of the run's canonical configuration (the restart key)
  double wall_s = 0.0;                 ///< wall time of the run [s] (0 when skipped)
  double cpu_s = 0.0;                  ///< its CPU time [s]
  std::size_t rank = 0;                ///< the MPI rank that ran it (0 without MPI)
  bool resumed = false;                ///< continued from its checkpoint
  double resumed_from_fraction = 0.0;  ///< of its planned strain, when continued [-]
  /// The packing's RNG seed; null when the run's configuration did not resolve.
  nlohmann::json seed = nullptr;

  [[nodiscard]] bool finished() const { return status == "ok" || status == "skipped"; }
};

/// runs/<name>/run.json: the record of a finished run and what it ran.
struct SweepRunFile {
  SweepRunRecord record;
  std::string tool_version;
  std::string config;                        ///< the sweep file's path
  nlohmann::json resolved_config = nullptr;  ///< the run's canonical [simulation] table
};

struct SweepAxis {
  std::string key;
  nlohmann::json values = nlohmann::json::array();  ///< as the sweep file gives them
};

struct SweepCounts {
  std::size_t runs = 0, ok = 0, skipped = 0, failed = 0, missing = 0, interrupted = 0, resumed = 0;
  /// The counts of `runs`' statuses (and of the resumed ones).
  [[nodiscard]] static SweepCounts of(const std::vector<SweepRunRecord>& runs);
};

struct SweepSummary {
  std::string tool_version;
  std::string config;         ///< the sweep file's path
  std::string config_sha256;  ///< its SHA-256
  std::vector<SweepAxis> keys;
  std::size_t ranks = 1;
  std::size_t threads_per_rank = 1;
  SweepCounts counts;
  std::vector<SweepRunRecord> runs;  ///< in plan order (last key fastest)
  std::string table_csv = "flowcurve.csv";
  std::string table_hdf5 = "flowcurve.h5";
  std::vector<std::string> warnings;
};

[[nodiscard]] nlohmann::json sweep_run_json(const SweepRunRecord& r);
/// One record; `where` names it in errors ("file: runs[3]").
[[nodiscard]] Expected<SweepRunRecord> parse_sweep_run(const nlohmann::json& j,
                                                       const std::string& where);

[[nodiscard]] nlohmann::json sweep_run_file_json(const SweepRunFile& f);
[[nodiscard]] Status write_sweep_run_file(const std::filesystem::path& run_dir,
                                          const SweepRunFile& f);
/// run_dir/run.json; an error when it is missing, not JSON or of another schema.
[[nodiscard]] Expected<SweepRunFile> read_sweep_run_file(const std::filesystem::path& run_dir);

[[nodiscard]] nlohmann::json sweep_json(const SweepSummary& s);
[[nodiscard]] Status write_sweep(const std::filesystem::path& dir, const SweepSummary& s);
[[nodiscard]] Expected<SweepSummary> parse_sweep(const nlohmann::json& j, const std::string& file);
/// dir/sweep.json.
[[nodiscard]] Expected<SweepSummary> read_sweep(const std::filesystem::path& dir);

}  // namespace shearrev::results
