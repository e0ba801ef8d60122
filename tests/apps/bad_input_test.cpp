// Issue 2 §7: every kind of bad input gets a one-line error naming the file and the place and
// what was expected, exit code 1, no crash, no hang and no half-written output.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using testing::run_shearrev;

const fs::path kDirectProfile = testing::source_dir() / "calibration" / "direct_stress_strain.toml";
const fs::path kAresProfile =
    testing::source_dir() / "calibration" / "ares_g2_cone25mm_0.1rad.toml";

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// A direct-form trace (time_s, stress_Pa, strain): rest, `legs` legs of amplitude `amp` at rate
// `rate`, rest. Newtonian stress 10 Pa per unit rate.
std::string direct_csv(int legs, double amp, double rate, double dt = 1e-3) {
  std::string s = "time_s,stress_Pa,strain\n";
  const double t0 = 0.2, leg_t = amp / rate, t_end = t0 + legs * leg_t;
  for (double t = 0.0; t < t_end + 0.2; t += dt) {
    double x = 0.0, v = 0.0;
    if (t > t0 && t < t_end) {
      const int k = static_cast<int>((t - t0) / leg_t);
      const double u = t - t0 - k * leg_t;
      x = (k % 2 == 0) ? rate * u : amp - rate * u;
      v = (k % 2 == 0) ? rate : -rate;
    } else if (t >= t_end) {
      x = (legs % 2 == 1) ? amp : 0.0;
    }
    s += std::to_string(t) + "," + std::to_string(10.0 * v) + "," + std::to_string(x) + "\n";
  }
  return s;
}

// The common contract: exit code 1, exactly one non-empty line on stderr that contains every
// `needles` string, and nothing written into `out_dir` (if given).
void expect_clean_failure(const testing::RunResult& r, const std::vector<std::string>& needles,
                          const fs::path& out_dir = {}) {
  EXPECT_EQ(r.exit_code, 1) << r.stderr_text;
  std::string err = r.stderr_text;
  while (!err.empty() && err.back() == '\n') err.pop_back();
  EXPECT_FALSE(err.empty());
  EXPECT_EQ(err.find('\n'), std::string::npos) << "more than one line on stderr:\n" << err;
  for (const auto& n : needles)
    EXPECT_NE(err.find(n), std::string::npos) << "missing '" << n << "' in: " << err;
  if (!out_dir.empty() && fs::exists(out_dir)) {
    for (const auto& e : fs::recursive_directory_iterator(out_dir)) {
      EXPECT_FALSE(e.is_regular_file()) << "partial output left behind: " << e.path();
    }
  }
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }
  testing::RunResult reversal(const fs::path& input, const fs::path& profile) {
    return run_shearrev({"reversal", input.string(), "--profile", profile.string(), "--eta0", "1.0",
                         "--out", (dir_ / "out").string()});
  }
  fs::path dir_;
};

TEST_F(BadInput, AMissingFileIsNamed) {
  expect_clean_failure(reversal(dir_ / "nope.csv", kDirectProfile), {"nope.csv"}, dir_ / "out");
  expect_clean_failure(run_shearrev({"info", (dir_ / "nope.tdms").string()}), {"nope.tdms"});
}

TEST_F(BadInput, AnEmptyFileIsNamed) {
  write_text(dir_ / "empty.csv", "");
  expect_clean_failure(reversal(dir_ / "empty.csv", kDirectProfile), {"empty.csv"}, dir_ / "out");
}

TEST_F(BadInput, AHeaderWithoutDataIsNamed) {
  write_text(dir_ / "header.csv", "time_s,stress_Pa,strain\n");
  expect_clean_failure(reversal(dir_ / "header.csv", kDirectProfile), {"header.csv"}, dir_ / "out");
}

TEST_F(BadInput, ANonNumericCellNamesItsLine) {
  write_text(dir_ / "text.csv", "time_s,stress_Pa,strain\n0,1,2\n0.001,abc,2\n");
  expect_clean_failure(reversal(dir_ / "text.csv", kDirectProfile), {"text.csv", "3"},
                       dir_ / "out");
}

TEST_F(BadInput, NanAndInfinitySamplesAreRejected) {
  write_text(dir_ / "nan.csv", "time_s,stress_Pa,strain\n0,1,2\n0.001,nan,2\n");
  expect_clean_failure(reversal(dir_ / "nan.csv", kDirectProfile), {"nan.csv"}, dir_ / "out");
  write_text(dir_ / "inf.csv", "time_s,stress_Pa,strain\n0,1,2\n0.001,inf,2\n");
  expect_clean_failure(reversal(dir_ / "inf.csv", kDirectProfile), {"inf.csv"}, dir_ / "out");
}

TEST_F(BadInput, AChannelThatIsNotInTheFileListsTheOnesThatAre) {
  write_text(dir_ / "cols.csv", "time_s,force,strain\n0,1,2\n0.001,1,2\n");
  expect_clean_failure(reversal(dir_ / "cols.csv", kDirectProfile),
                       {"cols.csv", "stress_Pa", "force"}, dir_ / "out");
}

TEST_F(BadInput, NoReversalIsAClearError) {
  write_text(dir_ / "oneleg.csv", direct_csv(1, 10.0, 5.0));
  expect_clean_failure(reversal(dir_ / "oneleg.csv", kDirectProfile), {"oneleg.csv", "reversal"},
                       dir_ / "out");
}

TEST_F(BadInput, LegsShorterThanTheMinimumStrainAreRejected) {
  write_text(dir_ / "short.csv", direct_csv(4, 0.1, 1.0));
  expect_clean_failure(reversal(dir_ / "short.csv", kDirectProfile), {"short.csv", "0.2"},
                       dir_ / "out");
}

TEST_F(BadInput, ProfileErrorsNameTheKey) {
  write_text(dir_ / "ok.csv", direct_csv(3, 10.0, 5.0));
  std::ifstream in(kAresProfile);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_NE(good.find("gain_N_m_per_V"), std::string::npos);
  auto replace_line = [&](const std::string& key, const std::string& line) {
    std::string out;
    std::size_t pos = 0;
    while (pos < good.size()) {
      std::size_t end = good.find('\n', pos);
      if (end == std::string::npos) end = good.size();
      std::string l = good.substr(pos, end - pos);
      if (l.rfind(key, 0) == 0) l = line;
      out += l + "\n";
      pos = end + 1;
    }
    return out;
  };
  write_text(dir_ / "missing.toml", replace_line("gain_N_m_per_V", ""));
  expect_clean_failure(reversal(dir_ / "ok.csv", dir_ / "missing.toml"),
                       {"missing.toml", "gain_N_m_per_V"}, dir_ / "out");
  write_text(dir_ / "type.toml", replace_line("gain_N_m_per_V", "gain_N_m_per_V = \"big\""));
  expect_clean_failure(reversal(dir_ / "ok.csv", dir_ / "type.toml"),
                       {"type.toml", "gain_N_m_per_V"}, dir_ / "out");
  write_text(dir_ / "negative.toml", replace_line("gain_N_m_per_V", "gain_N_m_per_V = -1.0e-3"));
  expect_clean_failure(reversal(dir_ / "ok.csv", dir_ / "negative.toml"),
                       {"negative.toml", "gain_N_m_per_V"}, dir_ / "out");
}

TEST_F(BadInput, AnUnwritableOutputDirectoryIsNamedAndNothingIsWritten) {
  write_text(dir_ / "ok.csv", direct_csv(3, 10.0, 5.0));
  write_text(dir_ / "blocker", "a file where a directory should be");
  const auto r =
      run_shearrev({"reversal", (dir_ / "ok.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1.0", "--out", (dir_ / "blocker" / "out").string()});
  expect_clean_failure(r, {"blocker"});
}

TEST_F(BadInput, TruncatedTdmsSegmentsAndLeadInsPastTheEndNameTheByteOffset) {
  // A valid TDMS file from the generator, then damaged copies of it.
  const fs::path good = dir_ / "good.tdms";
  auto made = run_shearrev({"synth", "reversal", "--profile", kAresProfile.string(), "--rate", "5",
                            "--legs", "3", "--sample-rate", "1000", "--out", good.string(),
                            "--truth", (dir_ / "truth.json").string()});
  ASSERT_EQ(made.exit_code, 0) << made.stderr_text;
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  write_text(dir_ / "truncated.tdms", bytes.substr(0, bytes.size() / 2));
  expect_clean_failure(reversal(dir_ / "truncated.tdms", kAresProfile), {"truncated.tdms", "byte"},
                       dir_ / "out");
  std::string past = bytes;
  for (int i = 0; i < 8; ++i)
    past[static_cast<std::size_t>(12 + i)] = static_cast<char>(i == 6 ? 0x7f : 0x00);
  write_text(dir_ / "pastend.tdms", past);
  expect_clean_failure(reversal(dir_ / "pastend.tdms", kAresProfile), {"pastend.tdms", "byte"},
                       dir_ / "out");
}

TEST_F(BadInput, InputFilesAreNeverModified) {
  write_text(dir_ / "ok.csv", direct_csv(3, 10.0, 5.0));
  const auto before = fs::last_write_time(dir_ / "ok.csv");
  const auto size = fs::file_size(dir_ / "ok.csv");
  (void)reversal(dir_ / "ok.csv", kDirectProfile);
  EXPECT_EQ(fs::last_write_time(dir_ / "ok.csv"), before);
  EXPECT_EQ(fs::file_size(dir_ / "ok.csv"), size);
}

}  // namespace
}  // namespace shearrev
