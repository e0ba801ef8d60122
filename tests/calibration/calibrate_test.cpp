#include "calibration/calibrate.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calibration/profile.hpp"
#include "signal/statistics.hpp"

namespace shearrev::calibration {
namespace {

using ::testing::HasSubstr;

InstrumentProfile cone_profile() {
  InstrumentProfile p;
  p.name = "test";
  p.valid_from = "2020-01-01";
  p.source_path = "test.toml";
  p.geometry =
      Geometry{.kind = GeometryKind::kConePlate, .radius_m = 0.0125, .cone_angle_rad = 0.1};
  p.torque = TorqueChannel{
      .column = "torque_V", .gain_N_m_per_V = 5e-4, .offset = {}, .time_constant_s = 5e-4};
  p.strain = StrainChannel{.column = "strain_V", .gain_rad_per_V = 0.125, .offset = {}};
  return p;
}

// A rest - triangle - rest run of a Newtonian fluid, written as the instrument would: strain
// 0 -> 10 -> 0 ... at `rate`, stress = eta * rate (signed), then volts through the profile's
// gains with offsets, a linear torque drift and white noise.
struct Protocol {
  double dt = 1e-3;
  double rest_before_s = 0.5;
  double rest_after_s = 0.5;
  double rate = 2.0;  // 1/s
  int legs = 3;
  double eta = 0.5;  // Pa s -> stress 1 Pa per 1/s
  double torque_offset_V = 0.137;
  double strain_offset_V = -0.42;
  double drift_V_per_s = 0.0;
  double torque_noise_V = 1e-4;
  double strain_noise_V = 1e-5;
  double quantum_V = 0.0;  // ADC step; 0 = none
  unsigned seed = 1;
};

struct Truth {
  std::vector<double> stress_Pa, strain;
};

Block make_block(const Protocol& r, const InstrumentProfile& p, Truth* truth = nullptr) {
  std::mt19937 rng(r.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double leg_s = 10.0 / r.rate;
  const double t_end = r.rest_before_s + r.legs * leg_s + r.rest_after_s;
  const auto n = static_cast<std::size_t>(t_end / r.dt);
  const double k_stress = p.torque.gain_N_m_per_V * p.geometry.stress_per_torque();
  const double k_strain = p.strain.gain_rad_per_V * p.geometry.strain_per_angle();
  Channel torque{.name = "torque_V", .unit = "V"};
  Channel strain{.name = "strain_V", .unit = "V"};
  auto quantise = [&](double v) {
    return r.quantum_V > 0 ? r.quantum_V * std::round(v / r.quantum_V) : v;
  };
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * r.dt;
    const double s = t - r.rest_before_s;
    double gamma = 0.0, sigma = 0.0;
    if (s > 0 && s < r.legs * leg_s) {
      const int leg = static_cast<int>(s / leg_s);
      const double u = s - leg * leg_s;
      gamma = leg % 2 == 0 ? r.rate * u : 10.0 - r.rate * u;
      sigma = (leg % 2 == 0 ? 1.0 : -1.0) * r.eta * r.rate;
    } else if (s >= r.legs * leg_s) {
      gamma = r.legs % 2 == 1 ? 10.0 : 0.0;
    }
    if (truth) {
      truth->stress_Pa.push_back(sigma);
      truth->strain.push_back(gamma);
    }
    torque.samples.push_back(quantise(sigma / k_stress + r.torque_offset_V + r.drift_V_per_s * t +
                                      r.torque_noise_V * unit(rng)));
    strain.samples.push_back(
        quantise(gamma / k_strain + r.strain_offset_V + r.strain_noise_V * unit(rng)));
  }
  for (Channel* c : {&torque, &strain}) {
    c->count = c->samples.size();
    c->decoded = true;
    c->time_base = TimeBase{.t0_s = 0.0, .dt_s = r.dt};
  }
  Block b;
  b.name = "run";
  b.channels = {torque, strain};
  return b;
}

TEST(RequiredChannels, ListsTheColumnsThatCalibrationReads) {
  InstrumentProfile p = cone_profile();
  EXPECT_EQ(required_channels(p), (std::vector<std::string>{"torque_V", "strain_V"}));
  p.direct = true;
  p.direct_channels = DirectChannels{.stress_column = "stress_Pa", .strain_column = "strain"};
  p.time_column = "time_s";
  EXPECT_EQ(required_channels(p), (std::vector<std::string>{"stress_Pa", "strain", "time_s"}));
}

TEST(CalibrateBlock, RecoversStressAndStrainWithAutoOffsetsWithinTheNoise) {
  const InstrumentProfile p = cone_profile();
  Protocol r;
  Truth truth;
  const Block b = make_block(r, p, &truth);
  auto c = calibrate_block(b, p, "run.csv", CalibrationOptions{.remove_drift = false});
  ASSERT_TRUE(c) << c.error().message;
  const double k_stress = p.torque.gain_N_m_per_V * p.geometry.stress_per_torque();
  EXPECT_NEAR(c->stress_per_volt_Pa, k_stress, 1e-9 * k_stress);
  // The auto offset is the mean of ~490 baseline samples of noise 1e-4 V: standard error
  // 4.5e-6 V; 5 standard errors is 2.3e-5 V.
  EXPECT_NEAR(c->torque_offset_V, r.torque_offset_V, 2.3e-5);
  EXPECT_NEAR(c->strain_offset_V, r.strain_offset_V, 5 * r.strain_noise_V / std::sqrt(490.0));
  EXPECT_TRUE(c->has_baseline_before);
  EXPECT_TRUE(c->has_baseline_after);
  EXPECT_FALSE(c->drift_removed);
  EXPECT_EQ(c->torque_time_constant_s, 5e-4);
  // Sample by sample, the error is the noise (1e-4 V = 0.0122 Pa) plus the offset error:
  // bounded by 6 sigma over 16000 samples (a 6-sigma excursion has probability 2e-9 each).
  const double stress_noise = r.torque_noise_V * k_stress;
  const double strain_noise = r.strain_noise_V * p.strain.gain_rad_per_V * 10.0;
  std::vector<double> err(c->stress_Pa.size());
  for (std::size_t k = 0; k < err.size(); ++k) {
    EXPECT_NEAR(c->stress_Pa[k], truth.stress_Pa[k], 6 * stress_noise + 3e-5 * k_stress) << k;
    EXPECT_NEAR(c->strain[k], truth.strain[k], 6 * strain_noise + 1e-5) << k;
    if (HasFailure()) break;
    err[k] = c->stress_Pa[k] - truth.stress_Pa[k];
  }
  EXPECT_NEAR(signal::mean(err), 0.0, 5 * stress_noise / std::sqrt(490.0));
  EXPECT_GT(c->motion_start_index, 400u);
  EXPECT_LT(c->motion_start_index, 520u);
  EXPECT_TRUE(c->warnings.empty()) << c->warnings.front();
}

TEST(CalibrateBlock, RemovesALinearTorqueDriftBetweenTheBaselines) {
  const InstrumentProfile p = cone_profile();
  Protocol r;
  r.drift_V_per_s = 2e-3;  // 31 mV over the 16 s run = 3.8 Pa, against a 1 Pa signal
  Truth truth;
  const Block b = make_block(r, p, &truth);
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(c->drift_removed);
  const double k_stress = c->stress_per_volt_Pa;
  // The drift is the difference of two baseline means (each ~490 samples, 4.5e-6 V standard
  // error) over ~15.5 s: standard error 4e-7 V/s; allow 5 of them.
  EXPECT_NEAR(c->drift_Pa_per_s, r.drift_V_per_s * k_stress, 2e-6 * k_stress);
  double worst = 0.0;
  std::vector<double> err;
  for (std::size_t k = 0; k < c->stress_Pa.size(); ++k)
    err.push_back(c->stress_Pa[k] - truth.stress_Pa[k]);
  const auto avg = signal::block_average(err);
  worst = std::abs(avg.mean);
  // After drift removal the residual is zero-mean noise: mean within 5 standard errors.
  EXPECT_LT(worst, 5 * avg.standard_error + 1e-12);
  // 3.8 Pa of drift against a 1 Pa stress is reported.
  ASSERT_FALSE(c->warnings.empty());
  EXPECT_THAT(c->warnings.front(), HasSubstr("drift"));
  EXPECT_THAT(c->warnings.front(), HasSubstr("run.csv"));
}

TEST(CalibrateBlock, ConsumingTheBlockGivesTheSameTraceInTheChannelsOwnStorage) {
  const InstrumentProfile p = cone_profile();
  Protocol r;
  r.drift_V_per_s = 2e-3;
  Block b = make_block(r, p);
  auto copied = calibrate_block(b, p, "run.csv");
  ASSERT_TRUE(copied) << copied.error().message;
  const double* storage = b.find_channel(p.torque.column)->samples.data();
  auto consumed = calibrate_block_consuming(b, p, "run.csv");
  ASSERT_TRUE(consumed) << consumed.error().message;
  // Bit for bit, and in the torque channel's former storage (no second copy of the samples).
  EXPECT_EQ(consumed->stress_Pa, copied->stress_Pa);
  EXPECT_EQ(consumed->strain, copied->strain);
  EXPECT_EQ(consumed->time_s, copied->time_s);
  EXPECT_EQ(consumed->stress_Pa.data(), storage);
  EXPECT_DOUBLE_EQ(consumed->stress_resolution_Pa, copied->stress_resolution_Pa);
  EXPECT_DOUBLE_EQ(consumed->strain_resolution, copied->strain_resolution);
  EXPECT_EQ(consumed->warnings, copied->warnings);
  EXPECT_TRUE(b.find_channel(p.torque.column)->samples.empty());
}

TEST(CalibrateBlock, UsesNumericOffsetsWhenThereIsNoBaseline) {
  InstrumentProfile p = cone_profile();
  p.torque.offset = Offset{.automatic = false, .volts = 0.137};
  p.strain.offset = Offset{.automatic = false, .volts = -0.42};
  Protocol r;
  r.rest_before_s = 0.0;
  r.rest_after_s = 0.0;
  Truth truth;
  const Block b = make_block(r, p, &truth);
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_FALSE(c->has_baseline_before);
  EXPECT_FALSE(c->drift_removed);
  EXPECT_EQ(c->torque_offset_V, 0.137);
  EXPECT_EQ(c->strain_offset_V, -0.42);
  const double k_stress = c->stress_per_volt_Pa;
  for (std::size_t k = 100; k < c->stress_Pa.size(); k += 997) {
    EXPECT_NEAR(c->stress_Pa[k], truth.stress_Pa[k], 6 * r.torque_noise_V * k_stress) << k;
  }
}

TEST(CalibrateBlock, AutoOffsetWithoutABaselineBeforeMotionIsAnError) {
  const InstrumentProfile p = cone_profile();
  Protocol r;
  r.rest_before_s = 0.0;
  auto c = calibrate_block(make_block(r, p), p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("run.csv"));
  EXPECT_THAT(c.error().message, HasSubstr("channels.torque.offset_V = \"auto\""));
  EXPECT_THAT(c.error().message, HasSubstr("baseline before motion"));
}

TEST(CalibrateBlock, AMissingChannelListsTheChannelsThatAreThere) {
  InstrumentProfile p = cone_profile();
  p.torque.column = "Torque (V)";
  auto c = calibrate_block(make_block(Protocol{}, cone_profile()), p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("run.csv"));
  EXPECT_THAT(c.error().message, HasSubstr("'Torque (V)'"));
  EXPECT_THAT(c.error().message, HasSubstr("'torque_V', 'strain_V'"));
}

TEST(CalibrateBlock, ANanSampleIsAnErrorNamingTheChannelAndSample) {
  const InstrumentProfile p = cone_profile();
  Block b = make_block(Protocol{}, p);
  b.channels[0].samples[1234] = std::numeric_limits<double>::quiet_NaN();
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("channel 'torque_V' sample 1234 is NaN"));
  b.channels[0].samples[1234] = 0.0;
  b.channels[1].samples[7] = std::numeric_limits<double>::infinity();
  c = calibrate_block(b, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("channel 'strain_V' sample 7 is +inf"));
}

TEST(CalibrateBlock, RejectsTooFewSamplesUndecodedChannelsAndUnequalLengths) {
  const InstrumentProfile p = cone_profile();
  Block b = make_block(Protocol{}, p);
  Block short_block = b;
  for (auto& ch : short_block.channels) ch.samples.resize(10);
  auto c = calibrate_block(short_block, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("at least"));
  Block unequal = b;
  unequal.channels[0].samples.pop_back();
  c = calibrate_block(unequal, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("equal lengths"));
  Block undecoded = b;
  undecoded.channels[1].samples.clear();
  undecoded.channels[1].decoded = false;
  c = calibrate_block(undecoded, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("not decoded"));
}

TEST(CalibrateBlock, AStrainThatNeverMovesIsAnError) {
  const InstrumentProfile p = cone_profile();
  Block b = make_block(Protocol{}, p);
  for (double& v : b.channels[1].samples) v = 0.3;
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("run.csv"));
  EXPECT_THAT(c.error().message, HasSubstr("no motion"));
}

TEST(CalibrateBlock, EstimatesTheAdcQuantisationStep) {
  const InstrumentProfile p = cone_profile();
  Protocol r;
  r.quantum_V = 20.0 / 65536.0;  // 16-bit over +-10 V
  r.torque_noise_V = 3 * r.quantum_V;
  const Block b = make_block(r, p);
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  const double step_Pa = r.quantum_V * c->stress_per_volt_Pa;  // 0.037 Pa
  // The data sit on an exact lattice, so the estimate is the step up to rounding.
  EXPECT_NEAR(c->stress_resolution_Pa, step_Pa, 1e-6 * step_Pa);
}

TEST(CalibrateBlock, WarnsWhenTheQuantisationStepIsCoarseAgainstTheStress) {
  const InstrumentProfile p = cone_profile();
  Protocol r;
  r.quantum_V = 0.0125;  // a coarse range: 122 Pa/V * 0.0125 V = 1.5 Pa steps, 1 Pa stress
  r.torque_noise_V = r.quantum_V;
  auto c = calibrate_block(make_block(r, p), p, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  bool warned = false;
  for (const auto& w : c->warnings) warned = warned || w.find("resolution") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(CalibrateBlock, UsesTheDirectFormAsIsAndAnExplicitTimeColumn) {
  InstrumentProfile p;
  p.name = "direct";
  p.valid_from = "2020-01-01";
  p.direct = true;
  p.has_geometry = false;
  p.direct_channels = DirectChannels{.stress_column = "stress_Pa", .strain_column = "strain"};
  p.time_column = "time_s";
  Block b;
  b.name = "sim";
  Channel t{.name = "time_s", .unit = "s"}, s{.name = "stress_Pa", .unit = "Pa"},
      g{.name = "strain"};
  for (int k = 0; k < 4000; ++k) {
    // Non-uniform but increasing times (steps between 1 and 3 ms).
    const double time = 0.5 + 0.002 * k + 0.0005 * std::sin(k);
    t.samples.push_back(time);
    const bool moving = k >= 200 && k < 3700;
    const double gamma = 0.3 + 0.01 * std::clamp(k - 200, 0, 3500);
    g.samples.push_back(gamma);
    s.samples.push_back(moving ? 5.0 : 0.25);  // a residual 0.25 Pa at rest is kept as is
  }
  for (Channel* ch : {&t, &s, &g}) {
    ch->decoded = true;
    ch->count = ch->samples.size();
  }
  b.channels = {t, s, g};
  auto c = calibrate_block(b, p, "sim.h5");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->time_s, b.channels[0].samples);
  EXPECT_EQ(c->stress_Pa[10], 0.25);
  EXPECT_EQ(c->stress_Pa[3000], 5.0);
  EXPECT_NEAR(c->strain[10], 0.0, 1e-12);  // zeroed at rest
  EXPECT_NEAR(c->strain[3000], 0.01 * 2800, 1e-9);
  EXPECT_FALSE(c->drift_removed);

  // With offset_Pa = "auto" the rest baseline is subtracted.
  p.direct_channels.stress_offset_given = true;
  p.direct_channels.stress_offset = Offset{.automatic = true};
  c = calibrate_block(b, p, "sim.h5");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NEAR(c->stress_Pa[10], 0.0, 1e-12);
  EXPECT_NEAR(c->stress_Pa[3000], 4.75, 1e-12);
}

TEST(CalibrateBlock, RejectsTimesThatDoNotIncrease) {
  InstrumentProfile p = cone_profile();
  p.time_column = "t";
  Block b = make_block(Protocol{}, p);
  Channel t{.name = "t", .unit = "s"};
  for (std::size_t k = 0; k < b.channels[0].samples.size(); ++k)
    t.samples.push_back(1e-3 * static_cast<double>(k));
  t.samples[500] = t.samples[499];
  t.decoded = true;
  t.count = t.samples.size();
  b.channels.push_back(t);
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("sample 500"));
}

TEST(QuantisationStep, IsZeroForAConstantAndSmallForUnquantisedData) {
  std::vector<double> same(100, 2.5);
  EXPECT_EQ(quantisation_step(same), 0.0);
  std::vector<double> lattice;
  for (int k = 0; k < 1000; ++k) lattice.push_back(0.01 * ((k * 7919) % 101) - 0.3);
  EXPECT_NEAR(quantisation_step(lattice), 0.01, 1e-9);
}

// Issue 16: a file's uniform time base is kept as a base (nothing stored) and its times are
// computed on access; the calibration must be the one of the same times stored as a channel.
TEST(CalibrateBlock, KeepsAUniformTimeBaseUnstoredAndCalibratesAsFromTheSameTimesInAColumn) {
  InstrumentProfile p = cone_profile();
  Protocol r;
  r.drift_V_per_s = 2e-4;  // the drift removal reads the times
  const Block uniform = make_block(r, p);
  Block column = uniform;
  auto times = sample_times(column, column.channels.front(), "run.csv");
  ASSERT_TRUE(times);
  column.channels.push_back(make_channel("time_s", *times, "s"));
  for (Channel& c : column.channels) {
    c.time_base.reset();
    if (c.name != "time_s") c.time_channel = "time_s";
  }
  InstrumentProfile with_column = p;
  with_column.time_column = "time_s";
  auto a = calibrate_block(uniform, p, "run.csv");
  auto b = calibrate_block(column, with_column, "run.csv");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_TRUE(a->time_s.is_uniform());
  EXPECT_TRUE(a->time_s.stored().empty());
  EXPECT_FALSE(b->time_s.is_uniform());
  ASSERT_TRUE(a->drift_removed);
  ASSERT_EQ(a->time_s.size(), b->time_s.size());
  for (std::size_t k = 0; k < a->time_s.size(); ++k) ASSERT_EQ(a->time_s[k], b->time_s[k]) << k;
  EXPECT_EQ(a->stress_Pa, b->stress_Pa);
  EXPECT_EQ(a->strain, b->strain);
  EXPECT_EQ(a->drift_Pa_per_s, b->drift_Pa_per_s);
  EXPECT_EQ(a->motion_start_time_s, b->motion_start_time_s);
  EXPECT_EQ(a->motion_end_index, b->motion_end_index);
}

// A uniform base too fine for its offset (a Unix-epoch clock at 1 ns) repeats computed times:
// the per-sample check still runs and names the sample.
TEST(CalibrateBlock, RejectsAUniformTimeBaseWhoseComputedTimesDoNotIncrease) {
  const InstrumentProfile p = cone_profile();
  Block b = make_block(Protocol{}, p);
  for (Channel& c : b.channels) c.time_base = TimeBase{.t0_s = 1.7e9, .dt_s = 1e-9};
  auto c = calibrate_block(b, p, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("sample times do not increase at sample"));
}

}  // namespace
}  // namespace shearrev::calibration
