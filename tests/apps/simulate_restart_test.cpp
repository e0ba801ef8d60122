// Restart continuity through the HDF5 files (issue 3 §3): a steady run of 0.1 strain, and the
// same run split into 0.05 strain + `--restart restart.h5` for another 0.05, must end in the same
// configuration to round-off. The restart file carries positions, radii, box strain, contact
// history, the neighbour-list bookkeeping and the corrector's reused-factor positions; dropping any
// of them changes the trajectory at the 1e-6 level (the PCG tolerance) within a few steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "io/readers.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using testing::run_shearrev;

class SimulateRestart : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("shearrev_restart_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // 60 spheres at phi = 0.45 with CLM friction: contacts form and slide within 0.05 strain, so
    // the tangential history matters; ~70 steps per half.
    std::ofstream(dir_ / "run.toml") << "[simulation]\n"
                                        "n_particles = 60\nphi = 0.45\nfriction = \"clm\"\n"
                                        "protocol = \"steady\"\nshear_rate = 1.0\n"
                                        "strain = 0.1\nequilibration_strain = 0.0\n"
                                        "output_interval = 0.01\nblocks = 2\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

const Block& block_named(const Dataset& d, const std::string& name) {
  auto it = std::find_if(d.blocks.begin(), d.blocks.end(),
                         [&](const Block& b) { return b.name == name; });
  EXPECT_NE(it, d.blocks.end()) << name;
  return *it;
}

double max_difference(const Block& a, const Block& b, const std::string& channel) {
  const Channel* ca = a.find_channel(channel);
  const Channel* cb = b.find_channel(channel);
  EXPECT_NE(ca, nullptr) << channel;
  EXPECT_NE(cb, nullptr) << channel;
  if (ca == nullptr || cb == nullptr) return INFINITY;
  EXPECT_EQ(ca->samples.size(), cb->samples.size()) << channel;
  double m = 0.0;
  for (std::size_t i = 0; i < std::min(ca->samples.size(), cb->samples.size()); ++i) {
    m = std::max(m, std::abs(ca->samples[i] - cb->samples[i]));
  }
  return m;
}

TEST_F(SimulateRestart, ASplitRunContinuedFromRestartH5EndsWhereTheUnsplitRunEnds) {
  const std::string config = (dir_ / "run.toml").string();
  auto whole = run_shearrev({"simulate", config, "--out", (dir_ / "whole").string()});
  ASSERT_EQ(whole.exit_code, 0) << whole.stderr_text;
  auto first = run_shearrev(
      {"simulate", config, "--set", "strain=0.05", "--out", (dir_ / "first").string()});
  ASSERT_EQ(first.exit_code, 0) << first.stderr_text;
  auto second =
      run_shearrev({"simulate", config, "--set", "strain=0.05", "--restart",
                    (dir_ / "first" / "restart.h5").string(), "--out", (dir_ / "second").string()});
  ASSERT_EQ(second.exit_code, 0) << second.stderr_text;

  auto a = io::read_any(dir_ / "whole" / "restart.h5");
  auto b = io::read_any(dir_ / "second" / "restart.h5");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(a->properties.get_number("strain").value_or(-1),
            b->properties.get_number("strain").value_or(-2));
  EXPECT_EQ(a->properties.get_number("steps").value_or(-1),
            b->properties.get_number("steps").value_or(-2));
  const Block& pa = block_named(*a, "particles");
  const Block& pb = block_named(*b, "particles");
  // Measured: positions differ by <= 3.7e-13 a and tangential histories by 1.1e-12 a after ~70
  // steps. The continued run sums its box strain from the saved value, so the strain differs in
  // its last bit and the (chaotic) contact dynamics amplify that; not bit for bit, but six orders
  // below what a lost piece of state does (the PCG tolerance alone is 1e-6, a reset history is
  // its full size ~1e-2 a). 1e-9 a keeps that margin on both sides.
  constexpr double kTolerance = 1e-9;
  for (const char* c : {"x", "y", "z"}) EXPECT_LE(max_difference(pa, pb, c), kTolerance) << c;
  const Block& ca = block_named(*a, "contacts");
  const Block& cb = block_named(*b, "contacts");
  for (const char* c : {"first", "second"}) EXPECT_EQ(max_difference(ca, cb, c), 0.0) << c;
  for (const char* c : {"xi_t_x", "xi_t_y", "xi_t_z"}) {
    EXPECT_LE(max_difference(ca, cb, c), kTolerance) << c;
  }
}

}  // namespace
}  // namespace shearrev
