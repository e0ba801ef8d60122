// Fault tests of long runs (issue 17): `simulate` and `sweep` killed (SIGKILL) or stopped
// (SIGTERM) mid-run continue from their last checkpoint (restart.h5) when the same command is run
// again, and end with the uninterrupted run's numbers. The truth is an uninterrupted run of the
// same configuration with checkpoints off (checkpoint_interval_s = 0), so the tests also show
// that taking checkpoints does not perturb a run. The runs are small (60 spheres, CLM, two
// reversals: ~1 s each in the dev build); the processes are killed when a checkpoint shows the
// wanted progress (polled from the file), never after a fixed time, so a slow machine only
// makes them slower.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "apps/checkpoint_wait.hpp"
#include "apps/run_command.hpp"
#include "io/readers.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using testing::checkpoint_fraction;
using testing::read_text_file;
using testing::run_shearrev;
using testing::start_shearrev;

constexpr const char* kConfig =
    "[simulation]\n"
    "n_particles = 60\nphi = 0.5\nfriction = \"clm\"\nprotocol = \"reversal\"\n"
    "shear_rate = 1.0\nstrain = 0.25\nreversals = 2\nequilibration_strain = 0.1\n"
    "output_interval = 0.02\nblocks = 4\ncheckpoint_interval_s = 0.02\n";

/// Largest relative difference of the numbers of two summary.json files, recursing into
/// objects and arrays, without the figures of an attempt (wall and CPU time, checkpoint counts,
/// resumed) and the provenance (it names the checkpoint interval and where the run resumed);
/// a structural difference or a differing string counts as infinity (and is reported).
double largest_difference(const json& a, const json& b, const std::string& where = "") {
  static const std::set<std::string> kAttempt = {
      "wall_s",       "cpu_s",   "cpu_seconds",           "checkpoints",
      "checkpoint_s", "resumed", "resumed_from_fraction", "checkpoint_interval_s",
      "provenance"};
  if (a.type() != b.type()) {
    ADD_FAILURE() << where << ": " << a.dump() << " vs " << b.dump();
    return INFINITY;
  }
  double worst = 0.0;
  if (a.is_object()) {
    for (const auto& [k, v] : a.items()) {
      if (kAttempt.count(k) != 0) continue;
      if (!b.contains(k)) {
        ADD_FAILURE() << where << "." << k << " missing";
        return INFINITY;
      }
      worst = std::max(worst, largest_difference(v, b[k], where + "." + k));
    }
  } else if (a.is_array()) {
    if (a.size() != b.size()) {
      ADD_FAILURE() << where << ": " << a.size() << " vs " << b.size() << " elements";
      return INFINITY;
    }
    for (std::size_t i = 0; i < a.size(); ++i) {
      worst =
          std::max(worst, largest_difference(a[i], b[i], where + "[" + std::to_string(i) + "]"));
    }
  } else if (a.is_number() && !a.is_boolean()) {
    const double x = a.get<double>();
    const double y = b.get<double>();
    if (x != y) worst = std::abs(x - y) / std::max(std::abs(x), 1e-300);
  } else if (a != b) {
    ADD_FAILURE() << where << ": " << a.dump() << " vs " << b.dump();
    return INFINITY;
  }
  return worst;
}

json read_json(const fs::path& p) { return json::parse(read_text_file(p)); }

/// Temporary files (core/atomic_file's "<name>.tmp<hex>") anywhere under `dir`.
std::vector<std::string> temporaries_under(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().filename().string().find(".tmp") != std::string::npos) {
      out.push_back(e.path().string());
    }
  }
  return out;
}

class SimulateCheckpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(std::string("checkpoint_") +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
    config_ = (dir_ / "run.toml").string();
    std::ofstream(config_) << kConfig;
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// The uninterrupted run, checkpoints off: the truth.
  fs::path reference() {
    const fs::path out = dir_ / "reference";
    auto r = run_shearrev({"simulate", config_, "--out", out.string(), "--set",
                           "checkpoint_interval_s=0", "--no-progress"});
    EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
    return out;
  }
  /// Starts the run into `out` and kills it (SIGKILL) at its first checkpoint past `fraction`.
  void kill_at(const fs::path& out, double fraction) {
    auto p = start_shearrev({"simulate", config_, "--out", out.string(), "--no-progress"},
                            dir_ / out.filename());
    ASSERT_TRUE(testing::wait_for_checkpoint(*p, {out / "restart.h5"}, fraction))
        << "the run ended before a checkpoint at " << fraction << ": " << p->wait().stderr_text;
    p->signal(SIGKILL);
    EXPECT_EQ(p->wait().exit_code, 128 + SIGKILL);
    ASSERT_FALSE(fs::exists(out / "summary.json"));  // killed before the end
  }
  /// Every output of `out` against the reference: numbers within 1e-10 relative, the trace
  /// and the samples byte for byte.
  void expect_same_as_reference(const fs::path& out, const fs::path& ref) {
    const json a = read_json(ref / "summary.json");
    const json b = read_json(out / "summary.json");
    // 1e-10: the bound; the continued run is bit-identical in practice (0 measured).
    EXPECT_LE(largest_difference(a, b), 1e-10);
    EXPECT_EQ(read_text_file(out / "virtual_daq.csv"), read_text_file(ref / "virtual_daq.csv"));
    EXPECT_EQ(read_text_file(out / "samples.csv"), read_text_file(ref / "samples.csv"));
    EXPECT_EQ(read_text_file(out / "initial.h5").empty(), false);
  }
  fs::path dir_;
  std::string config_;
};

TEST_F(SimulateCheckpoint, AKilledRunContinuedBySameCommandEndsWithTheUninterruptedNumbers) {
  const fs::path ref = reference();
  const fs::path out = dir_ / "killed";
  kill_at(out, 0.6);
  auto r = run_shearrev({"simulate", config_, "--out", out.string(), "--no-progress"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stdout_text.find("continued from the checkpoint"), std::string::npos)
      << r.stdout_text;
  const json s = read_json(out / "summary.json");
  EXPECT_TRUE(s["run"]["resumed"].get<bool>());
  EXPECT_GE(s["run"]["resumed_from_fraction"].get<double>(), 0.6);
  EXPECT_LT(s["run"]["resumed_from_fraction"].get<double>(), 1.0);
  // The counters carry on over the interruption.
  EXPECT_EQ(s["run"]["steps"], read_json(ref / "summary.json")["run"]["steps"]);
  expect_same_as_reference(out, ref);
}

TEST_F(SimulateCheckpoint, AKilledRunContinuedWithRestartFromItsCheckpointEndsTheSame) {
  const fs::path ref = reference();
  const fs::path killed = dir_ / "killed";
  kill_at(killed, 0.7);  // the "kill -9 at ~70 % of its strain"
  const fs::path out = dir_ / "continued";
  auto r = run_shearrev({"simulate", config_, "--restart", (killed / "restart.h5").string(),
                         "--out", out.string(), "--no-progress"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  expect_same_as_reference(out, ref);
  // The provenance names the run's own starting point, and where it was continued from.
  const json s = read_json(out / "summary.json");
  EXPECT_EQ(s["provenance"]["restart"], "");
  EXPECT_EQ(s["provenance"]["resumed_from"], (killed / "restart.h5").string());
}

TEST_F(SimulateCheckpoint, SigtermWritesACheckpointPrintsOneLineAndExitsWithCode75) {
  const fs::path ref = reference();
  const fs::path out = dir_ / "stopped";
  auto p = start_shearrev({"simulate", config_, "--out", out.string(), "--no-progress"},
                          dir_ / "stopped");
  ASSERT_TRUE(testing::wait_for_checkpoint(*p, {out / "restart.h5"}, 0.2));
  p->signal(SIGTERM);
  const auto r = p->wait();
  EXPECT_EQ(r.exit_code, 75) << r.stderr_text;
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("SIGTERM"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("run the same command again"), std::string::npos);
  // Nothing half-written: the checkpoint, no summary, no temporary file.
  EXPECT_TRUE(fs::exists(out / "restart.h5"));
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  EXPECT_TRUE(temporaries_under(out).empty());
  bool complete = true;
  EXPECT_GT(checkpoint_fraction(out / "restart.h5", &complete), 0.2);
  EXPECT_FALSE(complete);
  auto again = run_shearrev({"simulate", config_, "--out", out.string(), "--no-progress"});
  ASSERT_EQ(again.exit_code, 0) << again.stderr_text;
  expect_same_as_reference(out, ref);
}

TEST_F(SimulateCheckpoint, AFinishedRunIsLeftAloneAndFreshRunsItAgain) {
  const fs::path ref = reference();
  const std::string before = read_text_file(ref / "summary.json");
  auto r = run_shearrev({"simulate", config_, "--out", ref.string(), "--no-progress"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stdout_text.find("finished run"), std::string::npos) << r.stdout_text;
  EXPECT_EQ(read_text_file(ref / "summary.json"), before);  // not rewritten
  // Another configuration into the same directory: refused, naming the key.
  auto other = run_shearrev(
      {"simulate", config_, "--out", ref.string(), "--set", "seed=7", "--no-progress"});
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_NE(other.stderr_text.find("simulation.seed"), std::string::npos) << other.stderr_text;
  auto fresh = run_shearrev(
      {"simulate", config_, "--out", ref.string(), "--set", "seed=7", "--fresh", "--no-progress"});
  ASSERT_EQ(fresh.exit_code, 0) << fresh.stderr_text;
  EXPECT_EQ(read_json(ref / "summary.json")["provenance"]["seed"], 7);
}

TEST_F(SimulateCheckpoint, ACorruptedOrTruncatedCheckpointIsAOneLineErrorNotAFreshStart) {
  const fs::path out = dir_ / "broken";
  // A real checkpoint, then the same file cut in half, then bytes that are not HDF5 at all.
  auto p = start_shearrev({"simulate", config_, "--out", out.string(), "--no-progress"},
                          dir_ / "broken");
  ASSERT_TRUE(testing::wait_for_checkpoint(*p, {out / "restart.h5"}, 0.1));
  p->signal(SIGKILL);
  (void)p->wait();
  const std::string whole = read_text_file(out / "restart.h5");
  ASSERT_GT(whole.size(), 1000U);
  for (const std::string& content :
       {whole.substr(0, whole.size() / 2), std::string("not an HDF5 file\n")}) {
    std::ofstream(out / "restart.h5", std::ios::binary | std::ios::trunc) << content;
    auto r = run_shearrev({"simulate", config_, "--out", out.string(), "--no-progress"});
    EXPECT_EQ(r.exit_code, 1);
    ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
    EXPECT_NE(r.stderr_text.find((out / "restart.h5").string()), std::string::npos);
    EXPECT_NE(r.stderr_text.find("--fresh"), std::string::npos) << r.stderr_text;
    EXPECT_FALSE(fs::exists(out / "summary.json"));          // no silent fresh start
    EXPECT_EQ(read_text_file(out / "restart.h5"), content);  // left as it was
  }
  auto fresh =
      run_shearrev({"simulate", config_, "--out", out.string(), "--fresh", "--no-progress"});
  EXPECT_EQ(fresh.exit_code, 0) << fresh.stderr_text;
}

TEST_F(SimulateCheckpoint, ACheckpointOfAnotherConfigurationIsRefusedNamingTheDifferingKeys) {
  const fs::path out = dir_ / "other";
  kill_at(out, 0.1);
  auto r = run_shearrev({"simulate", config_, "--out", out.string(), "--set", "phi=0.48", "--set",
                         "reversals=3", "--no-progress"});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("simulation.phi: 0.5 vs 0.48"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("simulation.reversals: 2 vs 3"), std::string::npos);
  // The interval is not part of the configuration: changing it continues the run.
  auto same = run_shearrev({"simulate", config_, "--out", out.string(), "--set",
                            "checkpoint_interval_s=5", "--no-progress"});
  EXPECT_EQ(same.exit_code, 0) << same.stderr_text;
  EXPECT_TRUE(read_json(out / "summary.json")["run"]["resumed"].get<bool>());
}

TEST_F(SimulateCheckpoint, ANegativeCheckpointIntervalIsAOneLineError) {
  auto r = run_shearrev(
      {"simulate", config_, "--out", (dir_ / "x").string(), "--set", "checkpoint_interval_s=-1"});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("checkpoint_interval_s"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

// --- sweeps -------------------------------------------------------------------------------

class SweepCheckpoint : public SimulateCheckpoint {
 protected:
  void SetUp() override {
    SimulateCheckpoint::SetUp();
    sweep_ = (dir_ / "sweep.toml").string();
    std::ofstream(sweep_) << kConfig << "[sweep]\nseed = [1, 2]\n";
    reference_ = dir_ / "sweep_reference";
    std::string reference = kConfig;  // the same with checkpoints off
    const std::string every = "checkpoint_interval_s = 0.02";
    reference.replace(reference.find(every), every.size(), "checkpoint_interval_s = 0");
    std::ofstream(dir_ / "reference.toml") << reference << "[sweep]\nseed = [1, 2]\n";
  }
  /// The uninterrupted sweep's table (checkpoints off).
  std::string reference_table() {
    auto r = run_shearrev({"sweep", (dir_ / "reference.toml").string(), "--out",
                           reference_.string(), "--jobs", "2", "--no-progress"});
    EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
    return read_text_file(reference_ / "flowcurve.csv");
  }
  std::string sweep_;
  fs::path reference_;
};

TEST_F(SweepCheckpoint, AKilledSweepResumesItsInFlightRunsAndGivesTheUninterruptedTable) {
  const std::string table = reference_table();
  ASSERT_GT(table.size(), 50U);
  const fs::path out = dir_ / "sweep";
  auto p = start_shearrev({"sweep", sweep_, "--out", out.string(), "--jobs", "2", "--no-progress"},
                          dir_ / "sweep");
  ASSERT_TRUE(testing::wait_for_checkpoint(*p, testing::seed_sweep_checkpoints(out), 0.4))
      << p->wait().stderr_text;
  p->signal(SIGKILL);
  EXPECT_EQ(p->wait().exit_code, 128 + SIGKILL);
  auto r = run_shearrev({"sweep", sweep_, "--out", out.string(), "--jobs", "2", "--no-progress"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_EQ(read_text_file(out / "flowcurve.csv"), table);
  const json sweep = read_json(out / "sweep.json");
  int resumed = 0;
  double furthest = 0.0;  // the run the kill waited for had a checkpoint past 0.4
  for (const auto& run : sweep["runs"]) {
    EXPECT_EQ(run["status"], "ok") << run.dump();
    if (run["resumed"].get<bool>()) {
      ++resumed;
      EXPECT_GT(run["resumed_from_fraction"].get<double>(), 0.0) << run.dump();  // not from 0
      furthest = std::max(furthest, run["resumed_from_fraction"].get<double>());
    }
  }
  EXPECT_GE(resumed, 1) << sweep.dump(2);
  EXPECT_GE(furthest, 0.4) << sweep.dump(2);
  EXPECT_EQ(sweep["counts"]["resumed"], resumed);
  for (const char* name : {"seed=1", "seed=2"}) {  // each run's own summary says so too
    const json s = read_json(out / "runs" / name / "summary.json");
    EXPECT_EQ(s["run"]["resumed"].get<bool>(),
              sweep["runs"][name[5] == '1' ? 0 : 1]["resumed"].get<bool>());
  }
  EXPECT_FALSE(fs::exists(out / "runs" / ".seed=1.partial"));
  EXPECT_FALSE(fs::exists(out / "runs" / ".seed=2.partial"));
}

TEST_F(SweepCheckpoint, SigtermStopsTheSweepWithItsRunsCheckpointedAndTheRelaunchResumesThem) {
  const std::string table = reference_table();
  const fs::path out = dir_ / "sweep";
  // One run at a time: the second never starts before the signal.
  auto p = start_shearrev({"sweep", sweep_, "--out", out.string(), "--jobs", "1", "--no-progress"},
                          dir_ / "sweep");
  ASSERT_TRUE(testing::wait_for_checkpoint(*p, testing::seed_sweep_checkpoints(out), 0.2));
  p->signal(SIGTERM);
  const auto r = p->wait();
  EXPECT_EQ(r.exit_code, 75) << r.stderr_text;
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("run the same command again"), std::string::npos);
  const json stopped = read_json(out / "sweep.json");
  EXPECT_EQ(stopped["counts"]["interrupted"], 2) << stopped.dump(2);
  EXPECT_TRUE(temporaries_under(out).empty());
  auto again =
      run_shearrev({"sweep", sweep_, "--out", out.string(), "--jobs", "1", "--no-progress"});
  ASSERT_EQ(again.exit_code, 0) << again.stderr_text;
  EXPECT_EQ(read_text_file(out / "flowcurve.csv"), table);
  const json sweep = read_json(out / "sweep.json");
  EXPECT_TRUE(sweep["runs"][0]["resumed"].get<bool>()) << sweep.dump(2);
  EXPECT_FALSE(sweep["runs"][1]["resumed"].get<bool>());  // it had not started
}

}  // namespace
}  // namespace shearrev
