// `shearrev sweep` under OpenMPI: `mpirun --oversubscribe -n 2` must gather exactly the table
// of the serial run (same seeds, same grid), and a rank that dies must leave the other to
// finish, with the restart picking its runs up. Skips when mpirun is absent, unless
// SHEARREV_REQUIRE_MPI=1 (CI), in which case it fails.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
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
using shearrev::testing::read_text_file;
using testing::run_shearrev;

const fs::path kTiny = testing::fixtures_dir() / "sweep" / "tiny.toml";

/// mpirun's path from PATH, or "" when it is not installed.
std::string find_mpirun() {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "");
  for (std::string d; std::getline(dirs, d, ':');) {
    const fs::path p = fs::path(d) / "mpirun";
    if (!d.empty() && ::access(p.c_str(), X_OK) == 0) return p.string();
  }
  return {};
}

#define SHEARREV_REQUIRE_MPIRUN(mpirun)                          \
  do {                                                           \
    if ((mpirun).empty()) {                                      \
      const char* req = std::getenv("SHEARREV_REQUIRE_MPI");     \
      if (req != nullptr && std::string(req) == "1") {           \
        FAIL() << "mpirun not found but SHEARREV_REQUIRE_MPI=1"; \
      }                                                          \
      GTEST_SKIP() << "mpirun not installed";                    \
    }                                                            \
  } while (false)

/// mpirun -n 2 shearrev ARGS, allowed to run as root (CI), OpenMPI's exit-time leaks not
/// reported by ASan in the ranks, and `extra` mpirun options first.
testing::RunResult mpirun_shearrev(const std::string& mpirun, const std::vector<std::string>& args,
                                   const std::vector<std::string>& extra = {}) {
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  std::vector<std::string> argv = {
      mpirun, "--oversubscribe", "-n", "2", "-x", "ASAN_OPTIONS=detect_leaks=0"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  argv.push_back(testing::shearrev_binary().string());
  argv.insert(argv.end(), args.begin(), args.end());
  return testing::run(argv);
}

TEST(SweepMpi, TwoRanksGatherTheSerialTableByteForByte) {
  const std::string mpirun = find_mpirun();
  SHEARREV_REQUIRE_MPIRUN(mpirun);
  const fs::path dir = testing::scratch_dir("sweep_mpi");
  auto serial = run_shearrev({"sweep", kTiny.string(), "--out", (dir / "serial").string()});
  ASSERT_EQ(serial.exit_code, 0) << serial.stderr_text;
  auto mpi = mpirun_shearrev(mpirun, {"sweep", kTiny.string(), "--out", (dir / "mpi").string()});
  ASSERT_EQ(mpi.exit_code, 0) << mpi.stderr_text << mpi.stdout_text;
  const std::string a = read_text_file(dir / "serial" / "flowcurve.csv");
  ASSERT_GT(a.size(), 100U);
  EXPECT_EQ(read_text_file(dir / "mpi" / "flowcurve.csv"), a);
  const json sweep = json::parse(read_text_file(dir / "mpi" / "sweep.json"));
  EXPECT_EQ(sweep["ranks"], 2);
  EXPECT_EQ(sweep["counts"]["ok"], 4);
  // Runs are dealt round-robin: run i on rank i mod 2.
  for (std::size_t i = 0; i < sweep["runs"].size(); ++i) {
    EXPECT_EQ(sweep["runs"][i]["rank"], static_cast<int>(i % 2)) << i;
  }
  EXPECT_FALSE(fs::exists(dir / "mpi" / ".sweep"));  // the rank reports are cleaned up
}

TEST(SweepMpi, ARankThatDiesLeavesTheOtherToFinishAndTheRestartPicksItsRunsUp) {
  const std::string mpirun = find_mpirun();
  SHEARREV_REQUIRE_MPIRUN(mpirun);
  const fs::path dir = testing::scratch_dir("sweep_mpi_die");
  const fs::path out = dir / "out";
  // OpenMPI 4.1 by default kills the whole job when a rank exits non-zero or without
  // MPI_Finalize; these two options (the documented way to launch a sweep) let rank 0 finish.
  auto r = mpirun_shearrev(
      mpirun, {"sweep", kTiny.string(), "--out", out.string(), "--heartbeat-timeout", "3"},
      {"--mca", "orte_abort_on_non_zero_status", "0", "--mca", "orte_allowed_exit_without_sync",
       "1", "-x", "SHEARREV_SWEEP_TEST_DIE_RANK=1"});
  EXPECT_NE(r.stderr_text.find("rank 1 stopped reporting"), std::string::npos) << r.stderr_text;
  json sweep = json::parse(read_text_file(out / "sweep.json"));
  ASSERT_EQ(sweep["runs"].size(), 4U);
  EXPECT_EQ(sweep["runs"][0]["status"], "ok");  // rank 0's runs finished
  EXPECT_EQ(sweep["runs"][2]["status"], "ok");
  EXPECT_EQ(sweep["runs"][1]["status"], "missing");  // rank 1 died in its first run
  EXPECT_EQ(sweep["runs"][3]["status"], "missing");
  EXPECT_EQ(sweep["counts"]["missing"], 2);
  // The rerun (serial here) runs exactly the missing ones and completes the table.
  r = run_shearrev({"sweep", kTiny.string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  sweep = json::parse(read_text_file(out / "sweep.json"));
  EXPECT_EQ(sweep["counts"]["skipped"], 2);
  EXPECT_EQ(sweep["counts"]["ok"], 2);
  EXPECT_EQ(sweep["runs"][1]["status"], "ok");
  for (const auto& e : fs::directory_iterator(out / "runs")) {
    EXPECT_NE(e.path().filename().string().front(), '.') << e.path();  // leftovers removed
  }
}

// Issue 17: a run in flight when the sweep died continues from its checkpoint on the next
// launch, whichever way the sweep is launched; the checkpoints live in the run directories.
constexpr const char* kCheckpointed =
    "[simulation]\n"
    "n_particles = 60\nphi = 0.5\nfriction = \"clm\"\nprotocol = \"reversal\"\n"
    "shear_rate = 1.0\nstrain = 0.25\nreversals = 2\nequilibration_strain = 0.1\n"
    "output_interval = 0.02\nblocks = 4\ncheckpoint_interval_s = 0.02\n"
    "[sweep]\nseed = [1, 2]\n";

/// Writes the checkpointed sweep config into `dir` and runs it once uninterrupted (serial):
/// the reference table. Returns the config path.
fs::path checkpointed_sweep_with_reference(const fs::path& dir) {
  const fs::path config = dir / "sweep.toml";
  std::ofstream(config) << kCheckpointed;
  auto reference = run_shearrev(
      {"sweep", config.string(), "--out", (dir / "reference").string(), "--no-progress"});
  EXPECT_EQ(reference.exit_code, 0) << reference.stderr_text;
  return config;
}

int resumed_runs(const json& sweep) {
  int n = 0;
  for (const auto& run : sweep["runs"]) {
    if (run["resumed"].get<bool>()) {
      ++n;
      EXPECT_GT(run["resumed_from_fraction"].get<double>(), 0.0) << run.dump();
    }
  }
  return n;
}

TEST(SweepMpi, AKilledSweepRelaunchedUnderMpirunResumesItsInFlightRunsFromTheirCheckpoints) {
  const std::string mpirun = find_mpirun();
  SHEARREV_REQUIRE_MPIRUN(mpirun);
  const fs::path dir = testing::scratch_dir("sweep_mpi_resume");
  const fs::path config = checkpointed_sweep_with_reference(dir);
  const fs::path out = dir / "out";
  {
    auto p = testing::start_shearrev(
        {"sweep", config.string(), "--out", out.string(), "--jobs", "2", "--no-progress"},
        dir / "killed");
    ASSERT_TRUE(testing::wait_for_checkpoint(*p, testing::seed_sweep_checkpoints(out), 0.3));
    p->signal(SIGKILL);
    (void)p->wait();
  }
  auto r = mpirun_shearrev(mpirun, {"sweep", config.string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text << r.stdout_text;
  const json sweep = json::parse(read_text_file(out / "sweep.json"));
  EXPECT_EQ(sweep["ranks"], 2);
  EXPECT_GE(resumed_runs(sweep), 1) << sweep.dump(2);
  EXPECT_EQ(read_text_file(out / "flowcurve.csv"),
            read_text_file(dir / "reference" / "flowcurve.csv"));
}

TEST(SweepMpi, SigtermToMpirunCheckpointsEveryRankAndTheRelaunchResumes) {
  const std::string mpirun = find_mpirun();
  SHEARREV_REQUIRE_MPIRUN(mpirun);
  const fs::path dir = testing::scratch_dir("sweep_mpi_sigterm");
  const fs::path config = checkpointed_sweep_with_reference(dir);
  const fs::path out = dir / "out";
  {
    ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
    ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
    testing::Background p(
        {mpirun, "--oversubscribe", "-n", "2", "-x", "ASAN_OPTIONS=detect_leaks=0",
         testing::shearrev_binary().string(), "sweep", config.string(), "--out", out.string()},
        dir / "mpirun");
    ASSERT_TRUE(testing::wait_for_checkpoint(p, testing::seed_sweep_checkpoints(out), 0.2));
    p.signal(SIGTERM);  // mpirun passes it on to every rank
    const auto stopped = p.wait();
    EXPECT_NE(stopped.exit_code, 0);
    EXPECT_NE(stopped.stderr_text.find("run the same command again"), std::string::npos)
        << stopped.stderr_text;
  }
  auto r = mpirun_shearrev(mpirun, {"sweep", config.string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text << r.stdout_text;
  const json sweep = json::parse(read_text_file(out / "sweep.json"));
  EXPECT_EQ(resumed_runs(sweep), 2) << sweep.dump(2);  // both ranks were in their run
  EXPECT_EQ(read_text_file(out / "flowcurve.csv"),
            read_text_file(dir / "reference" / "flowcurve.csv"));
}

}  // namespace
}  // namespace shearrev
