// The files of `shearrev sweep` (lib/results/sweep): the key set of sweep.json and run.json as
// the command has written them, the write -> read round trip, one-line errors naming the file
// and the key, and the counts.
#include "results/sweep.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "core/atomic_file.hpp"
#include "key_paths.hpp"
#include "test_paths.hpp"

namespace shearrev::results {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

SweepRunRecord record(const std::string& name, const std::string& status) {
  SweepRunRecord r;
  r.name = name;
  r.dir = "runs/" + name;
  r.values = {{"seed", 1}, {"shear_rate", 0.3}};
  r.status = status;
  r.error = status == "failed" ? "run.toml: no" : "";
  r.options_sha256 = "ab12";
  r.wall_s = 1.5;
  r.cpu_s = 2.25;
  r.rank = 1;
  r.resumed = status == "ok";
  r.resumed_from_fraction = r.resumed ? 0.5 : 0.0;
  r.seed = 1;
  return r;
}

SweepSummary example() {
  SweepSummary s;
  s.tool_version = "0.test";
  s.config = "sweep.toml";
  s.config_sha256 = "cd34";
  s.keys = {{.key = "seed", .values = {1, 2}}, {.key = "shear_rate", .values = {0.3}}};
  s.ranks = 2;
  s.threads_per_rank = 3;
  s.runs = {record("seed=1,shear_rate=0.3", "ok"), record("seed=2,shear_rate=0.3", "failed")};
  s.counts = SweepCounts::of(s.runs);
  s.warnings = {"1 of 2 runs failed or are missing (see sweep.json); the table holds the others"};
  return s;
}

TEST(SweepFiles, TheKeysAreTheContractOfTheFilesTheCommandWrites) {
  // The key paths of sweep.json and run.json as `shearrev sweep` wrote them before the files
  // were typed (stop 23).
  const std::set<std::string> sweep = {"config",
                                       "config_sha256",
                                       "counts",
                                       "counts.failed",
                                       "counts.interrupted",
                                       "counts.missing",
                                       "counts.ok",
                                       "counts.resumed",
                                       "counts.runs",
                                       "counts.skipped",
                                       "keys",
                                       "keys[].key",
                                       "keys[].values",
                                       "ranks",
                                       "runs",
                                       "runs[].cpu_s",
                                       "runs[].dir",
                                       "runs[].error",
                                       "runs[].name",
                                       "runs[].options_sha256",
                                       "runs[].rank",
                                       "runs[].resumed",
                                       "runs[].resumed_from_fraction",
                                       "runs[].seed",
                                       "runs[].status",
                                       "runs[].values",
                                       "runs[].values.seed",
                                       "runs[].values.shear_rate",
                                       "runs[].wall_s",
                                       "schema",
                                       "tables",
                                       "tables.csv",
                                       "tables.hdf5",
                                       "threads_per_rank",
                                       "tool_version",
                                       "warnings"};
  const json j = sweep_json(example());
  EXPECT_EQ(testing::key_paths(j), sweep);
  EXPECT_EQ(j["schema"], "shearrev.sweep.v1");
  EXPECT_EQ(j["tables"]["csv"], "flowcurve.csv");
  const json run = sweep_run_file_json(
      SweepRunFile{.record = record("seed=1,shear_rate=0.3", "ok"),
                   .tool_version = "0.test",
                   .config = "sweep.toml",
                   .resolved_config = json{{"simulation", {{"n_particles", 20}}}}});
  std::set<std::string> run_keys;
  for (auto it = run.begin(); it != run.end(); ++it) run_keys.insert(it.key());
  EXPECT_EQ(run_keys, (std::set<std::string>{"config", "cpu_s", "dir", "error", "name",
                                             "options_sha256", "rank", "resolved_config", "resumed",
                                             "resumed_from_fraction", "schema", "seed", "status",
                                             "tool_version", "values", "wall_s"}));
  EXPECT_EQ(run["schema"], "shearrev.sweep_run.v1");
}

TEST(SweepFiles, WritingThenReadingGivesTheSameSummaryAndRunRecord) {
  const fs::path dir = shearrev::testing::scratch_dir("sweep_files");
  const SweepSummary s = example();
  ASSERT_TRUE(write_sweep(dir, s));
  auto back = read_sweep(dir);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(sweep_json(*back), sweep_json(s));
  EXPECT_EQ(back->counts.ok, 1u);
  EXPECT_EQ(back->counts.failed, 1u);
  EXPECT_EQ(back->counts.resumed, 1u);
  EXPECT_TRUE(back->runs[0].finished());
  EXPECT_FALSE(back->runs[1].finished());

  const SweepRunFile f{.record = s.runs[0],
                       .tool_version = "0.test",
                       .config = "sweep.toml",
                       .resolved_config = json{{"simulation", {{"n_particles", 20}}}}};
  ASSERT_TRUE(write_sweep_run_file(dir, f));
  auto run = read_sweep_run_file(dir);
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(sweep_run_file_json(*run), sweep_run_file_json(f));
  EXPECT_EQ(run->record.options_sha256, "ab12");
}

TEST(SweepFiles, AWrongTypeOrSchemaIsOneLineNamingTheFileAndTheKey) {
  json j = sweep_json(example());
  j["runs"][1]["wall_s"] = "slow";
  auto bad = parse_sweep(j, "d/sweep.json");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("d/sweep.json: runs[1].wall_s"), std::string::npos)
      << bad.error().message;
  EXPECT_EQ(bad.error().message.find('\n'), std::string::npos);
  j = sweep_json(example());
  j["counts"]["ok"] = -1;
  auto count = parse_sweep(j, "d/sweep.json");
  ASSERT_FALSE(count);
  EXPECT_NE(count.error().message.find("counts.ok"), std::string::npos) << count.error().message;
  j = sweep_json(example());
  j["schema"] = "shearrev.simulation.v1";
  auto schema = parse_sweep(j, "d/sweep.json");
  ASSERT_FALSE(schema);
  EXPECT_NE(schema.error().message.find("expected 'shearrev.sweep.v1'"), std::string::npos)
      << schema.error().message;
  // A run directory without run.json (a run that never finished) is an error, not a record.
  const fs::path empty = shearrev::testing::scratch_dir("sweep_files_empty");
  EXPECT_FALSE(read_sweep_run_file(empty));
}

}  // namespace
}  // namespace shearrev::results
