// `shearrev convert` keeps what the analysis needs (issue 12 item 8): for every pair of the
// formats it writes (CSV, LVM, TDMS, HDF5), the samples, the units, the block metadata and the
// time base survive, `info --json` shows dt_s, and `reversal` reads the converted file and gives
// the same result as on the original. The inputs are written here: a direct-form raw CSV with
// `# sample_rate_hz` and a `time_s` column (the case that failed: converted to TDMS, reversal
// said "channel ... has no time base"), and one with a sample rate and no time column.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/dataset.hpp"
#include "io/readers.hpp"
#include "tests/apps/run_command.hpp"
#include "tests/test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using testing::read_text_file;
using testing::run_shearrev;

const fs::path kDirectProfile = testing::source_dir() / "calibration" / "direct_stress_strain.toml";
constexpr const char* kFormats[] = {"csv", "lvm", "tdms", "h5"};

/// A triangle of 3 legs of strain 10 at 2 1/s sampled at 1 kHz (stress = eta_H rate +
/// eta_C rate (1 - exp(-strain/0.7)), eta_H = 10, eta_C = 20 Pa s; seeded noise), with a gap
/// channel in mm. `time_column`: a `time_s` column as well as the sample rate.
void write_raw_csv(const fs::path& path, bool time_column) {
  std::ofstream out(path, std::ios::binary);
  out << "# sample_rate_hz: 1000\n# operator: lab A\n# temperature_C: 21.5\n";
  out << (time_column ? "time_s," : "") << "stress_Pa,strain,gap [mm]\n";
  std::mt19937 rng(5);
  std::normal_distribution<double> z(0.0, 1.0);
  const double dt = 1e-3, t0 = 0.5, amp = 10.0, rate = 2.0, leg_t = amp / rate;
  const int legs = 3;
  const double t_end = t0 + legs * leg_t;
  const auto n = static_cast<std::size_t>((t_end + 0.5) / dt);
  char line[160];
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    double x = 0.0, v = 0.0, gamma = 0.0, dir = 0.0;
    if (t > t0 && t < t_end) {
      const int k = std::min(static_cast<int>((t - t0) / leg_t), legs - 1);
      const double w = t - t0 - k * leg_t;
      dir = (k % 2 == 0) ? 1.0 : -1.0;
      x = ((k % 2 == 0) ? 0.0 : amp) + dir * rate * w;
      v = dir * rate;
      gamma = rate * w;
    } else if (t >= t_end) {
      x = amp;
    }
    const double g = 1.0 - std::exp(-std::max(0.0, gamma - 0.2) / 0.7);
    const double stress = 10.0 * v + dir * 20.0 * rate * g + 0.2 * z(rng);
    if (time_column) {
      std::snprintf(line, sizeof line, "%.3f,%.6f,%.8f,%.4f\n", t, stress, x, 1.0 + 1e-3 * z(rng));
    } else {
      std::snprintf(line, sizeof line, "%.6f,%.8f,%.4f\n", stress, x, 1.0 + 1e-3 * z(rng));
    }
    out << line;
  }
}

class ConvertRoundTrip : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(std::string("convert_") +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// `in` converted to `out`; fails the test on a non-zero exit.
  void convert(const fs::path& in, const fs::path& out) {
    const auto r = run_shearrev({"convert", in.string(), out.string()});
    ASSERT_EQ(r.exit_code, 0) << in << " -> " << out << ": " << r.stderr_text;
  }

  /// eta_H of the summary of `reversal` on `file` (direct profile, eta0 = 1 Pa s).
  double reversal_eta_h(const fs::path& file, const std::string& tag) {
    const fs::path out = dir_ / ("rev_" + tag);
    const auto r = run_shearrev({"reversal", file.string(), "--profile", kDirectProfile.string(),
                                 "--eta0", "1.0", "--out", out.string()});
    EXPECT_EQ(r.exit_code, 0) << file << ": " << r.stderr_text;
    if (r.exit_code != 0) return std::nan("");
    const json s = json::parse(read_text_file(out / file.stem() / "summary.json"));
    return s["summary"]["eta_H"].get<double>();
  }

  /// Checks one converted file against the original (samples, units, metadata, time base).
  void expect_same(const Dataset& want, const fs::path& path, const std::string& pair) {
    auto got = io::read_any(path);
    ASSERT_TRUE(got.has_value()) << pair << ": " << got.error().message;
    ASSERT_EQ(got->blocks.size(), 1U) << pair;
    const Block& w = want.blocks[0];
    const Block& g = got->blocks[0];
    // Metadata: the lab's own key survives (CSV `# key`, TDMS group, LVM segment, HDF5 prop:).
    EXPECT_EQ(g.properties.get("operator"), "lab A") << pair;
    for (const char* name : {"stress_Pa", "strain", "gap"}) {
      const Channel* wc = w.find_channel(name);
      const Channel* gc = g.find_channel(name);
      ASSERT_NE(wc, nullptr) << name;
      ASSERT_NE(gc, nullptr) << pair << ": " << name << " not in " << g.channel_list();
      EXPECT_EQ(gc->unit, wc->unit) << pair << ": " << name;
      // Values as read (gap: mm x 1e-3 in float64) go through text with 10 significant
      // digits: equal to 5e-11 relative (1e-10 allowed).
      ASSERT_EQ(gc->samples.size(), wc->samples.size()) << pair << ": " << name;
      for (std::size_t k = 0; k < wc->samples.size(); ++k) {
        ASSERT_NEAR(gc->samples[k], wc->samples[k], 1e-10 * std::abs(wc->samples[k]))
            << pair << ": " << name << " sample " << k;
      }
      auto tw = sample_times(w, *wc, "want");
      auto tg = sample_times(g, *gc, pair);
      ASSERT_TRUE(tw.has_value()) << tw.error().message;
      ASSERT_TRUE(tg.has_value()) << pair << ": " << tg.error().message;
      ASSERT_EQ(tg->size(), tw->size()) << pair;
      // Times: t0 + k dt in float64 against the written times (10 digits) - 1e-9 s.
      for (std::size_t k = 0; k < tw->size(); k += 997) {
        EXPECT_NEAR((*tg)[k], (*tw)[k], 1e-9) << pair << ": " << name << " sample " << k;
      }
      const auto base = effective_uniform_time_base(g, *gc);
      ASSERT_TRUE(base.has_value()) << pair << ": " << name << " has no uniform time base";
      EXPECT_NEAR(base->dt_s, 1e-3, 1e-12) << pair;
    }
    EXPECT_EQ(g.find_channel("gap")->unit, "m") << pair;  // mm converted to SI on reading
  }

  fs::path dir_;
};

TEST_F(ConvertRoundTrip, EveryFormatPairKeepsTheTimeColumnTheUnitsAndTheMetadata) {
  const fs::path raw = dir_ / "raw.csv";
  write_raw_csv(raw, /*time_column=*/true);
  auto want = io::read_any(raw);
  ASSERT_TRUE(want.has_value()) << want.error().message;
  const double eta_h = reversal_eta_h(raw, "raw");
  ASSERT_TRUE(std::isfinite(eta_h));
  EXPECT_NEAR(eta_h, 10.0, 0.1);  // the truth, well within the noise of 3 legs
  for (const char* from : kFormats) {
    const fs::path source = dir_ / (std::string("src.") + from);
    if (std::string(from) == "csv") {
      fs::copy_file(raw, source);
    } else {
      convert(raw, source);
    }
    for (const char* to : kFormats) {
      const std::string pair = std::string(from) + " -> " + to;
      const fs::path target = dir_ / (std::string("out_") + from + "_to." + to);
      convert(source, target);
      expect_same(*want, target, pair);
      // info --json shows the uniform time base of every channel.
      const auto info = run_shearrev({"info", target.string(), "--json"});
      ASSERT_EQ(info.exit_code, 0) << pair << ": " << info.stderr_text;
      const json doc = json::parse(info.stdout_text);
      for (const auto& channel : doc["blocks"][0]["channels"]) {
        ASSERT_TRUE(channel["dt_s"].is_number()) << pair << ": " << channel["name"];
        EXPECT_NEAR(channel["dt_s"].get<double>(), 1e-3, 1e-12) << pair << ": " << channel["name"];
      }
      // The analysis reads it and finds the same eta_H (the samples and times are the same).
      EXPECT_NEAR(reversal_eta_h(target, std::string(from) + "_" + to), eta_h, 1e-9 * eta_h)
          << pair;
    }
  }
}

TEST_F(ConvertRoundTrip, EveryFormatPairKeepsASampleRateWithoutATimeColumn) {
  const fs::path raw = dir_ / "rate_only.csv";
  write_raw_csv(raw, /*time_column=*/false);
  auto want = io::read_any(raw);
  ASSERT_TRUE(want.has_value()) << want.error().message;
  ASSERT_TRUE(want->blocks[0].channels[0].time_base.has_value());
  for (const char* from : kFormats) {
    const fs::path source = dir_ / (std::string("src.") + from);
    if (std::string(from) == "csv") {
      fs::copy_file(raw, source);
    } else {
      convert(raw, source);
    }
    for (const char* to : kFormats) {
      const std::string pair = std::string(from) + " -> " + to;
      const fs::path target = dir_ / (std::string("out_") + from + "_to." + to);
      convert(source, target);
      expect_same(*want, target, pair);
    }
  }
}

TEST_F(ConvertRoundTrip, InfoShowsDtOfACsvWithATimeColumnAndASampleRate) {
  // The CSV of issue 12 item 8: `# sample_rate_hz: 2000` and a `time_s` column; info --json
  // said dt_s null.
  const fs::path csv = dir_ / "daq.csv";
  std::ofstream(csv, std::ios::binary)
      << "# sample_rate_hz: 2000\ntime_s,strain_V [V],torque_V [V]\n"
         "0,0.1,0.2\n0.0005,0.11,0.21\n0.001,0.12,0.22\n0.0015,0.13,0.23\n";
  const auto info = run_shearrev({"info", csv.string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.stderr_text;
  const json doc = json::parse(info.stdout_text);
  for (const auto& channel : doc["blocks"][0]["channels"]) {
    ASSERT_TRUE(channel["dt_s"].is_number()) << channel;
    EXPECT_NEAR(channel["dt_s"].get<double>(), 5e-4, 1e-15);
  }
  EXPECT_EQ(doc["blocks"][0]["channels"][1]["time_channel"], "time_s");
  // Converted to TDMS the channels carry wf_increment and the time channel link.
  const fs::path tdms = dir_ / "daq.tdms";
  convert(csv, tdms);
  auto back = io::read_tdms(tdms);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  const Channel* strain = back->blocks.at(0).find_channel("strain_V");
  ASSERT_NE(strain, nullptr);
  ASSERT_TRUE(strain->time_base.has_value());
  EXPECT_NEAR(strain->time_base->dt_s, 5e-4, 1e-15);
  EXPECT_EQ(strain->time_channel, "time_s");
  EXPECT_EQ(strain->unit, "V");
}

TEST_F(ConvertRoundTrip, AnUnevenTimeColumnSurvivesTdmsAsATimeChannel) {
  const fs::path csv = dir_ / "uneven.csv";
  std::ofstream(csv, std::ios::binary) << "time [s],x [V]\n0,1\n0.1,2\n0.35,3\n1,4\n";
  const fs::path tdms = dir_ / "uneven.tdms";
  convert(csv, tdms);
  auto back = io::read_tdms(tdms, ReadOptions{.channels = {"x"}});
  ASSERT_TRUE(back.has_value()) << back.error().message;
  const Block& b = back->blocks.at(0);
  const Channel* x = b.find_channel("x");
  ASSERT_NE(x, nullptr);
  EXPECT_FALSE(x->time_base.has_value());
  EXPECT_EQ(x->time_channel, "time");
  auto t = sample_times(b, *x, "uneven.tdms");  // the time channel is decoded with x
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_EQ(*t, (std::vector<double>{0.0, 0.1, 0.35, 1.0}));
}

}  // namespace
}  // namespace shearrev
