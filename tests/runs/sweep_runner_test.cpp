// Running a sweep plan on this process (lib/runs/sweep_runner.hpp): the thread pool runs every
// run once and reports it, a second pass skips them by their restart key, and a stop request
// starts nothing. The tiny fixture's runs take well under a second each.
#include "runs/sweep_runner.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "runs/sweep_plan.hpp"
#include "test_paths.hpp"

namespace shearrev::runs {
namespace {
namespace fs = std::filesystem;

const fs::path kTiny = testing::fixtures_dir() / "sweep" / "tiny.toml";

TEST(SweepPool, RunsEveryRunOnceReportsProgressAndSkipsFinishedRunsTheSecondTime) {
  const fs::path out = testing::scratch_dir("runs_pool");
  fs::create_directories(out / "runs");
  auto plan = make_sweep_plan(kTiny.string());
  ASSERT_TRUE(plan) << plan.error().message;
  const std::vector<std::size_t> all = assign_ranks(*plan, 1, 0);
  std::map<std::string, int> done;
  int ticks = 0;
  bool ticks_consistent = true;
  const SweepPoolCallbacks callbacks{
      .on_tick =
          [&](const SweepPoolProgress& p) {
            ++ticks;
            ticks_consistent = ticks_consistent && p.total == all.size() &&
                               p.finished + p.running.size() <= p.total;
          },
      .on_run_done =
          [&](const PlannedRun& run, const results::SweepRunRecord& rec) {
            done[run.name + ":" + rec.status]++;
          }};
  auto records =
      run_sweep_pool(*plan, all, {.jobs = 2, .tick_interval = std::chrono::milliseconds(1)},
                     {.out = out}, callbacks);
  ASSERT_TRUE(records) << records.error().message;
  ASSERT_EQ(records->size(), plan->runs.size());
  ASSERT_EQ(done.size(), plan->runs.size());
  for (const PlannedRun& run : plan->runs) {
    EXPECT_EQ(done[run.name + ":ok"], 1) << run.name;
    ASSERT_TRUE((*records)[run.index]);
    EXPECT_EQ((*records)[run.index]->status, "ok") << (*records)[run.index]->error;
    EXPECT_TRUE(already_done(out / "runs" / run.name, run));
    EXPECT_FALSE(fs::exists(partial_dir(out / "runs", run.name)));
  }
  EXPECT_GT(ticks, 0);
  EXPECT_TRUE(ticks_consistent);

  auto again = run_sweep_pool(*plan, all, {.jobs = 1}, {.out = out});
  ASSERT_TRUE(again);
  for (const auto& rec : *again) {
    ASSERT_TRUE(rec);
    EXPECT_EQ(rec->status, "skipped");
  }
}

TEST(SweepPool, StartsNoRunOnceAStopIsRequested) {
  const fs::path out = testing::scratch_dir("runs_pool_stop");
  fs::create_directories(out / "runs");
  auto plan = make_sweep_plan(kTiny.string());
  ASSERT_TRUE(plan);
  auto records = run_sweep_pool(*plan, assign_ranks(*plan, 1, 0), {.jobs = 2},
                                {.out = out, .stop_requested = [] { return true; }});
  ASSERT_TRUE(records);
  for (const auto& rec : *records) EXPECT_FALSE(rec);
  EXPECT_TRUE(fs::is_empty(out / "runs"));
}

TEST(SweepPool, RejectsInvalidOptionsNamingTheField) {
  auto plan = make_sweep_plan(kTiny.string());
  ASSERT_TRUE(plan);
  auto zero = run_sweep_pool(*plan, {0}, {.jobs = 0}, {.out = "x"});
  ASSERT_FALSE(zero);
  EXPECT_NE(zero.error().message.find("jobs = 0"), std::string::npos) << zero.error().message;
  auto no_out = run_sweep_pool(*plan, {0}, {}, {});
  ASSERT_FALSE(no_out);
  EXPECT_NE(no_out.error().message.find("out"), std::string::npos);
  auto outside = run_sweep_pool(*plan, {7}, {}, {.out = "x"});
  ASSERT_FALSE(outside);
}

}  // namespace
}  // namespace shearrev::runs
