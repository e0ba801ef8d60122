// End-to-end tests of `shearrev sweep` (serial path, thread pool): a tiny grid of 24-particle
// steady runs (tests/fixtures/sweep/tiny.toml; a run takes well under a second) goes in; one
// directory per run, the gathered flow-curve table, sweep.json and the restart logic come out.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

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

json read_json(const fs::path& p) { return json::parse(read_text_file(p)); }

/// The fixture with its [sweep] table replaced by `sweep_table`.
fs::path write_config(const fs::path& dir, const std::string& sweep_table,
                      const std::string& name = "sweep.toml") {
  std::string text = read_text_file(kTiny);
  text = text.substr(0, text.find("[sweep]"));
  const fs::path p = dir / name;
  std::ofstream(p) << text << sweep_table;
  return p;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(Sweep, RunsTheFullGridIntoOneDirectoryPerRunAndGathersOneTable) {
  const fs::path dir = testing::scratch_dir("sweep_grid");
  const fs::path out = dir / "out";
  auto r = run_shearrev({"sweep", kTiny.string(), "--out", out.string(), "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  // Keys in alphabetical order, values in the shortest exact form.
  const std::vector<std::string> names = {"seed=1,shear_rate=0.3", "seed=1,shear_rate=3",
                                          "seed=2,shear_rate=0.3", "seed=2,shear_rate=3"};
  for (const auto& n : names) {
    const fs::path run_dir = out / "runs" / n;
    for (const char* f :
         {"summary.json", "virtual_daq.csv", "samples.csv", "restart.h5", "run.json"}) {
      EXPECT_TRUE(fs::exists(run_dir / f)) << run_dir / f;
    }
    const json rj = read_json(run_dir / "run.json");
    EXPECT_EQ(rj["status"], "ok");
    EXPECT_EQ(rj["options_sha256"].get<std::string>().size(), 64U);
    const json summary = read_json(run_dir / "summary.json");
    EXPECT_EQ(summary["provenance"]["seed"], rj["seed"]);
  }
  // No temporary directory is left behind.
  for (const auto& e : fs::directory_iterator(out / "runs")) {
    EXPECT_NE(e.path().filename().string().front(), '.') << e.path();
  }
  const auto table = lines_of(read_text_file(out / "flowcurve.csv"));
  ASSERT_EQ(table.size(), 5U);
  EXPECT_EQ(table[0],
            "seed,shear_rate,shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,"
            "eta_contact,eta_repulsion,contact_number,frictional_contact_number,"
            "eta_hydro_stderr,eta_contact_stderr,eta_contact_dashpot,max_overlap");
  // Grouped by seed, rates ascending within a group (stress rises with rate here).
  EXPECT_EQ(table[1].substr(0, 8), "1,0.3,0.");
  EXPECT_EQ(table[2].substr(0, 4), "1,3,");
  EXPECT_EQ(table[3].substr(0, 6), "2,0.3,");
  // One curve per seed, each readable as a table by the onset fit's reader.
  for (const char* g : {"seed=1", "seed=2"}) {
    const fs::path curve = out / "curves" / (std::string(g) + ".csv");
    ASSERT_TRUE(fs::exists(curve)) << curve;
    auto ds = io::read_any(curve);
    ASSERT_TRUE(ds.has_value()) << ds.error().message;
    const Channel* s = ds->blocks.front().find_channel("stress_reduced");
    ASSERT_NE(s, nullptr);
    ASSERT_EQ(s->samples.size(), 2U);
    EXPECT_LT(s->samples[0], s->samples[1]);
    EXPECT_NE(ds->blocks.front().find_channel("eta_r_stderr"), nullptr);
  }
  auto h5 = io::read_hdf5(out / "flowcurve.h5");
  ASSERT_TRUE(h5.has_value()) << h5.error().message;
  ASSERT_NE(h5->blocks.front().find_channel("eta_r"), nullptr);
  EXPECT_EQ(h5->blocks.front().find_channel("eta_r")->samples.size(), 4U);
  const json sweep = read_json(out / "sweep.json");
  EXPECT_EQ(sweep["schema"], "shearrev.sweep.v1");
  EXPECT_EQ(sweep["counts"]["ok"], 4);
  ASSERT_EQ(sweep["runs"].size(), 4U);
  EXPECT_EQ(sweep["runs"][0]["name"], names[0]);
  EXPECT_EQ(sweep["runs"][0]["values"]["shear_rate"], 0.3);
  EXPECT_GT(sweep["runs"][0]["cpu_s"].get<double>(), 0.0);
}

TEST(Sweep, RestartSkipsFinishedRunsAndRerunsChangedOrMissingOnes) {
  const fs::path dir = testing::scratch_dir("sweep_restart");
  const fs::path out = dir / "out";
  const fs::path first = write_config(dir, "[sweep]\nseed = [1, 2]\n");
  auto r = run_shearrev({"sweep", first.string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const std::string kept = read_text_file(out / "runs" / "seed=1" / "run.json");
  const auto kept_time = fs::last_write_time(out / "runs" / "seed=1" / "summary.json");
  // seed=2 is replaced by seed=3; seed=1 stays as it was.
  const fs::path second = write_config(dir, "[sweep]\nseed = [1, 3]\n", "second.toml");
  r = run_shearrev({"sweep", second.string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  json sweep = read_json(out / "sweep.json");
  EXPECT_EQ(sweep["runs"][0]["status"], "skipped");
  EXPECT_EQ(sweep["runs"][1]["status"], "ok");
  EXPECT_EQ(read_text_file(out / "runs" / "seed=1" / "run.json"), kept);
  EXPECT_EQ(fs::last_write_time(out / "runs" / "seed=1" / "summary.json"), kept_time);
  EXPECT_EQ(lines_of(read_text_file(out / "flowcurve.csv")).size(), 3U);
  // A changed option changes the hash: the run of the same name is redone.
  std::string text = read_text_file(second);
  text.replace(text.find("\nstrain = 0.2"), 13, "\nstrain = 0.15");
  std::ofstream(dir / "third.toml") << text;
  fs::remove_all(out / "runs" / "seed=3");
  r = run_shearrev({"sweep", (dir / "third.toml").string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  sweep = read_json(out / "sweep.json");
  EXPECT_EQ(sweep["runs"][0]["status"], "ok");  // hash differs from the recorded one
  EXPECT_EQ(sweep["runs"][1]["status"], "ok");  // missing
  EXPECT_NE(read_text_file(out / "runs" / "seed=1" / "run.json"), kept);
}

TEST(Sweep, UnknownKeyIsAOneLineErrorAndWritesNothing) {
  const fs::path dir = testing::scratch_dir("sweep_unknown");
  const fs::path cfg = write_config(dir, "[sweep]\nseed = [1, 2]\nphii = [0.5]\n");
  const fs::path out = dir / "out";
  auto r = run_shearrev({"sweep", cfg.string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("sweep.phii"), std::string::npos) << r.stderr_text;
  // The error names the line of the key: the fixture's lines before [sweep], then 3.
  const std::string prefix = read_text_file(kTiny).substr(0, read_text_file(kTiny).find("[sweep]"));
  const auto line = std::count(prefix.begin(), prefix.end(), '\n') + 3;
  EXPECT_NE(r.stderr_text.find(":" + std::to_string(line) + ":"), std::string::npos)
      << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
  // An unknown key outside [sweep] is named too.
  std::ofstream(dir / "bad2.toml") << "[simulation]\nn_particle = 20\n[sweep]\nseed = [1]\n";
  r = run_shearrev({"sweep", (dir / "bad2.toml").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.stderr_text.find("simulation.n_particle"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
  // No [sweep] table at all.
  std::ofstream(dir / "bad3.toml") << "[simulation]\nn_particles = 20\n";
  r = run_shearrev({"sweep", (dir / "bad3.toml").string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.stderr_text.find("no [sweep] table"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
}

TEST(Sweep, AFailedRunIsReportedWhileTheOthersFinish) {
  const fs::path dir = testing::scratch_dir("sweep_failed");
  // phi = 0.95 cannot be a sphere packing: that run fails; phi = 0.45 runs.
  const fs::path cfg = write_config(dir, "[sweep]\nphi = [0.95, 0.45]\n");
  const fs::path out = dir / "out";
  auto r = run_shearrev({"sweep", cfg.string(), "--out", out.string(), "--jobs", "2"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.stderr_text.find("run phi=0.95 failed"), std::string::npos) << r.stderr_text;
  const json sweep = read_json(out / "sweep.json");
  ASSERT_EQ(sweep["runs"].size(), 2U);
  EXPECT_EQ(sweep["runs"][0]["status"], "failed");
  EXPECT_FALSE(sweep["runs"][0]["error"].get<std::string>().empty());
  EXPECT_EQ(sweep["runs"][1]["status"], "ok");
  EXPECT_EQ(sweep["counts"]["failed"], 1);
  EXPECT_FALSE(fs::exists(out / "runs" / "phi=0.95"));
  EXPECT_TRUE(fs::exists(out / "runs" / "phi=0.45" / "run.json"));
  EXPECT_EQ(lines_of(read_text_file(out / "flowcurve.csv")).size(), 2U);  // header + the good run
}

}  // namespace
}  // namespace shearrev
