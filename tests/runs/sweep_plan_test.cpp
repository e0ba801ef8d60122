// The plan of `shearrev sweep` (lib/runs/sweep_plan.hpp): grid expansion, run names and groups,
// the restart key, and the errors of a bad [sweep] table.
#include "runs/sweep_plan.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_paths.hpp"

namespace shearrev::runs {
namespace {
namespace fs = std::filesystem;

const fs::path kTiny = testing::fixtures_dir() / "sweep" / "tiny.toml";

/// The tiny fixture's text up to its [sweep] table.
std::string base_text() {
  std::ifstream in(kTiny);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  return text.substr(0, text.find("[sweep]"));
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

TEST(SweepPlan, ExpandsTheGridWithTheFirstKeySlowest) {
  // [sweep] shear_rate = [0.3, 3.0], seed = [1, 2]: keys in byte-wise order, seed first.
  auto plan = make_sweep_plan(kTiny.string());
  ASSERT_TRUE(plan) << plan.error().message;
  ASSERT_EQ(plan->keys.size(), 2U);
  EXPECT_EQ(plan->keys[0].key, "seed");
  EXPECT_EQ(plan->keys[1].key, "shear_rate");
  EXPECT_EQ(plan->keys[1].labels, (std::vector<std::string>{"0.3", "3"}));
  const std::vector<std::string> names = {"seed=1,shear_rate=0.3", "seed=1,shear_rate=3",
                                          "seed=2,shear_rate=0.3", "seed=2,shear_rate=3"};
  const std::vector<std::string> groups = {"seed=1", "seed=1", "seed=2", "seed=2"};
  ASSERT_EQ(plan->runs.size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    const PlannedRun& run = plan->runs[i];
    EXPECT_EQ(run.index, i);
    EXPECT_EQ(run.name, names[i]);
    EXPECT_EQ(run.group, groups[i]) << "the rate keys do not split a flow curve";
    ASSERT_TRUE(run.config) << run.config_error;
    EXPECT_EQ(run.config->params.seed, i / 2 + 1);
    EXPECT_EQ(run.values["seed"], i / 2 + 1);
    EXPECT_EQ(run.hash, options_sha256(*run.config));
    EXPECT_EQ(run.hash.size(), 64U);
  }
  EXPECT_EQ(plan->runs[1].values["shear_rate"], 3.0);
  EXPECT_EQ(plan->runs[1].overrides, (std::vector<std::string>{"seed=1", "shear_rate=3"}));
  EXPECT_EQ(plan->config_sha256.size(), 64U);
}

TEST(SweepPlan, GivesEqualConfigurationsTheSameRestartKeyWhateverTheFileLayout) {
  const fs::path dir = testing::scratch_dir("runs_plan_key");
  const fs::path a = write(dir, "a.toml", base_text() + "[sweep]\nseed = [1, 2]\n");
  // The same configuration in another layout: a comment, the [sweep] table first, phi written
  // as 0.450.
  const fs::path b =
      write(dir, "b.toml",
            "# another layout\n[sweep]\nseed = [2]\n" +
                base_text().replace(base_text().find("phi = 0.45"), 10, "phi = 0.450"));
  const fs::path c = write(dir, "c.toml", base_text() + "[sweep]\nseed = [2]\nmu = [0.5]\n");
  auto pa = make_sweep_plan(a.string());
  auto pb = make_sweep_plan(b.string());
  auto pc = make_sweep_plan(c.string());
  ASSERT_TRUE(pa && pb && pc);
  ASSERT_EQ(pa->runs.size(), 2U);
  ASSERT_EQ(pb->runs.size(), 1U);
  EXPECT_EQ(pa->runs[1].hash, pb->runs[0].hash);
  EXPECT_NE(pa->runs[0].hash, pa->runs[1].hash);
  EXPECT_NE(pa->runs[1].hash, pc->runs[0].hash) << "mu differs";
  EXPECT_NE(pa->config_sha256, pb->config_sha256) << "the files differ";
}

TEST(SweepPlan, RejectsAValueThatCannotNameARunDirectoryNamingFileLineAndKey) {
  const fs::path dir = testing::scratch_dir("runs_plan_bad");
  const fs::path p =
      write(dir, "bad.toml", base_text() + "[sweep]\nfriction = [\"clm\", \"a/b\"]\n");
  auto plan = make_sweep_plan(p.string());
  ASSERT_FALSE(plan);
  EXPECT_NE(plan.error().message.find(p.string() + ":"), std::string::npos) << plan.error().message;
  EXPECT_NE(plan.error().message.find("sweep.friction[1]"), std::string::npos)
      << plan.error().message;
  EXPECT_NE(plan.error().message.find("cannot name a run directory"), std::string::npos)
      << plan.error().message;
  const fs::path twice = write(dir, "twice.toml", base_text() + "[sweep]\nseed = [1, 1]\n");
  auto repeated = make_sweep_plan(twice.string());
  ASSERT_FALSE(repeated);
  EXPECT_NE(repeated.error().message.find("listed twice"), std::string::npos);
  const fs::path unknown = write(dir, "unknown.toml", base_text() + "[sweep]\nphii = [0.4]\n");
  auto typo = make_sweep_plan(unknown.string());
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("unknown key 'sweep.phii'"), std::string::npos);
}

TEST(SweepPlan, KeepsARunWhoseConfigurationIsInvalidWithItsError) {
  const fs::path dir = testing::scratch_dir("runs_plan_invalid");
  const fs::path p = write(dir, "phi.toml", base_text() + "[sweep]\nphi = [0.45, 0.9]\n");
  auto plan = make_sweep_plan(p.string());
  ASSERT_TRUE(plan) << plan.error().message;
  ASSERT_EQ(plan->runs.size(), 2U);
  EXPECT_TRUE(plan->runs[0].config);
  EXPECT_FALSE(plan->runs[1].config);
  EXPECT_NE(plan->runs[1].config_error.find("phi"), std::string::npos)
      << plan->runs[1].config_error;
  EXPECT_TRUE(plan->runs[1].hash.empty());
  EXPECT_TRUE(full_record(plan->runs[1], {}).seed.is_null());
}

TEST(AssignRanks, DealsTheRunsRoundRobin) {
  auto plan = make_sweep_plan(kTiny.string());
  ASSERT_TRUE(plan);
  EXPECT_EQ(assign_ranks(*plan, 3, 1), (std::vector<std::size_t>{1}));
  EXPECT_EQ(plan->runs[3].rank, 0);
  EXPECT_EQ(assign_ranks(*plan, 3, 0), (std::vector<std::size_t>{0, 3}));
  EXPECT_EQ(assign_ranks(*plan, 1, 0), (std::vector<std::size_t>{0, 1, 2, 3}));
}

}  // namespace
}  // namespace shearrev::runs
