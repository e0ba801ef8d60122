#include "calibration/profile.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "calibration/profile_toml.hpp"
#include "test_paths.hpp"

namespace shearrev::calibration {
namespace {

using ::testing::HasSubstr;

std::filesystem::path bundled(const std::string& name) {
  return shearrev::testing::source_dir() / "calibration" / name;
}

constexpr double kNewtonMetresPerGramCentimetre = 9.80665e-5;  // 1 g cm of torque [N m]

const char* const kValid = R"(
[instrument]
name = "test rig"
valid_from = 2020-02-29
version = 3

[geometry]
kind = "cone_plate"
radius_m = 0.0125
cone_angle_rad = 0.1

[channels.torque]
column = "torque_V"
gain_N_m_per_V = 1.0e-3
offset_V = "auto"
time_constant_s = 0.0

[channels.strain]
column = "strain_V"
gain_rad_per_V = 0.1
offset_V = 0.25
)";

// Replaces the first occurrence of `from` in kValid by `to` (the test asserts it is there).
std::string edited(const std::string& from, const std::string& to) {
  std::string text = kValid;
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// Parses text that must fail and returns the message; checks it names the file.
std::string error_of(const std::string& text) {
  auto p = parse_profile(text, "lab/rig.toml");
  EXPECT_FALSE(p) << "expected an error";
  if (p) return "";
  EXPECT_THAT(p.error().message, HasSubstr("lab/rig.toml"));
  EXPECT_EQ(p.error().message.find('\n'), std::string::npos) << "one line";
  return p.error().message;
}

TEST(ParseProfile, ReadsEveryFieldOfTheVoltageForm) {
  auto p = parse_profile(kValid, "rig.toml");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->name, "test rig");
  EXPECT_EQ(p->valid_from, "2020-02-29");
  EXPECT_EQ(p->version, 3);
  EXPECT_EQ(p->source_path, "rig.toml");
  EXPECT_FALSE(p->direct);
  EXPECT_EQ(p->geometry.kind, GeometryKind::kConePlate);
  EXPECT_DOUBLE_EQ(p->geometry.radius_m, 0.0125);
  EXPECT_EQ(p->torque.column, "torque_V");
  EXPECT_DOUBLE_EQ(p->torque.gain_N_m_per_V, 1e-3);
  EXPECT_TRUE(p->torque.offset.automatic);
  EXPECT_FALSE(p->strain.offset.automatic);
  EXPECT_DOUBLE_EQ(p->strain.offset.volts, 0.25);
  EXPECT_FALSE(p->solvent.has_value());
}

TEST(ParseProfile, AcceptsTheDateAsAStringAndIntegersAsNumbers) {
  std::string text = edited("valid_from = 2020-02-29", "valid_from = \"2021-06-30\"");
  text.replace(text.find("offset_V = 0.25"), 15, "offset_V = 0");
  auto p = parse_profile(text, "rig.toml");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->valid_from, "2021-06-30");
  EXPECT_DOUBLE_EQ(p->strain.offset.volts, 0.0);
}

TEST(ParseProfile, ReadsTheBundledConeProfileAndItsConstants) {
  auto p = load_profile(bundled("ares_g2_cone25mm_0.1rad.toml"));
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->geometry.kind, GeometryKind::kConePlate);
  EXPECT_DOUBLE_EQ(p->geometry.radius_m, 0.0125);
  EXPECT_DOUBLE_EQ(p->geometry.cone_angle_rad, 0.1);
  EXPECT_TRUE(p->torque.offset.automatic);
  EXPECT_TRUE(p->strain.offset.automatic);
  EXPECT_GT(p->torque.time_constant_s, 0.0);
  // docs/physics.md 7.2: 23.97 Pa per g cm, quoted to 4 significant figures (tolerance half a unit
  // in the last digit); strain constant 10 per rad exactly.
  EXPECT_NEAR(p->geometry.stress_per_torque() * kNewtonMetresPerGramCentimetre, 23.97, 0.005);
  EXPECT_NEAR(p->geometry.strain_per_angle(), 10.0, 1e-12);
}

TEST(ParseProfile, ReadsTheBundledPlateProfileAndItsConstant) {
  auto p = load_profile(bundled("ares_g2_plate8mm.toml"));
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->geometry.kind, GeometryKind::kParallelPlate);
  // 2/(pi R^3) at R = 4 mm: 975.5 Pa per g cm, quoted to 4 significant figures.
  EXPECT_NEAR(p->geometry.stress_per_torque() * kNewtonMetresPerGramCentimetre, 975.5, 0.05);
  EXPECT_NEAR(p->geometry.strain_per_angle(), 0.004 / 1e-3, 1e-12);
}

TEST(ParseProfile, ReadsTheBundledDirectProfile) {
  auto p = load_profile(bundled("direct_stress_strain.toml"));
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_TRUE(p->direct);
  EXPECT_FALSE(p->has_geometry);
  EXPECT_EQ(p->direct_channels.stress_column, "stress_Pa");
  EXPECT_EQ(p->direct_channels.strain_column, "strain");
  EXPECT_EQ(p->time_column, "time_s");
  EXPECT_FALSE(p->direct_channels.stress_offset_given);
}

TEST(ParseProfile, TheBuiltInDirectProfileIsTheBundledFileWithoutItsComments) {
  // The simulator and `compare` calibrate simulated traces with the built-in text; a user's
  // `shearrev reversal --profile calibration/direct_stress_strain.toml` must read them alike.
  auto without_comments = [](std::string_view text) {
    std::string out;
    std::size_t at = 0;
    while (at < text.size()) {
      std::size_t end = text.find('\n', at);
      if (end == std::string_view::npos) end = text.size();
      const std::string_view line = text.substr(at, end - at);
      if (!line.empty() && line.front() != '#') out += std::string(line) + "\n";
      at = end + 1;
    }
    return out;
  };
  std::ifstream in(bundled("direct_stress_strain.toml"), std::ios::binary);
  ASSERT_TRUE(in);
  const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(without_comments(direct_stress_strain_profile_toml()), without_comments(file));
  auto p = direct_stress_strain_profile();
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_TRUE(p->direct);
  EXPECT_EQ(p->direct_channels.stress_column, "stress_Pa");
  EXPECT_TRUE(p->direct_channels.time_constant_given);
  EXPECT_EQ(p->direct_channels.time_constant_s, 0.0);
}

TEST(ParseProfile, ReadsEverySolventModel) {
  const std::string models[] = {
      "[solvent]\nmodel = \"constant\"\neta0_Pa_s = 0.98\n",
      "[solvent]\nmodel = \"arrhenius\"\neta_ref_Pa_s = 1.78\nT_ref_C = 20\nEa_over_R_K = 3000\n",
      "[solvent]\nmodel = \"vft\"\nA_Pa_s = 1e-4\nB_K = 1000\nT0_K = 150\n",
      "[solvent]\nmodel = \"cheng\"\nglycerol_mass_fraction = 0.983\n"};
  for (const auto& m : models) {
    auto p = parse_profile(std::string(kValid) + m, "rig.toml");
    ASSERT_TRUE(p) << m << ": " << p.error().message;
    ASSERT_TRUE(p->solvent.has_value());
  }
}

TEST(ParseProfile, MissingGainNamesTheFileAndTheKey) {
  const std::string msg = error_of(edited("gain_N_m_per_V = 1.0e-3\n", ""));
  EXPECT_THAT(msg, HasSubstr("channels.torque.gain_N_m_per_V"));
  EXPECT_THAT(msg, HasSubstr("missing"));
}

TEST(ParseProfile, MissingTableNamesTheTable) {
  const std::string msg = error_of(edited("[instrument]", "[instrumentx]"));
  EXPECT_THAT(msg, HasSubstr("instrumentx"));  // unknown top-level table, caught first
  std::string no_geometry = edited("kind = \"cone_plate\"", "");
  no_geometry.replace(no_geometry.find("[geometry]"), 10, "");
  no_geometry.replace(no_geometry.find("radius_m = 0.0125"), 17, "");
  no_geometry.replace(no_geometry.find("cone_angle_rad = 0.1"), 20, "");
  EXPECT_THAT(error_of(no_geometry), HasSubstr("'geometry'"));
}

TEST(ParseProfile, GainGivenAsAStringIsAWrongTypeWithItsLine) {
  const std::string msg =
      error_of(edited("gain_N_m_per_V = 1.0e-3", "gain_N_m_per_V = \"1.0e-3\""));
  EXPECT_THAT(msg, HasSubstr("channels.torque.gain_N_m_per_V"));
  EXPECT_THAT(msg, HasSubstr("\"1.0e-3\" (a string)"));
  EXPECT_THAT(msg, HasSubstr("lab/rig.toml:14:"));  // line 14 of kValid
  EXPECT_THAT(msg, HasSubstr("expected a positive gain"));
}

TEST(ParseProfile, KeepsTheMessageOnOneLineForAMultiLineStringValue) {
  const std::string msg =
      error_of(edited("gain_N_m_per_V = 1.0e-3", "gain_N_m_per_V = \"\"\"1.0e-3\nV\"\"\""));
  EXPECT_THAT(msg, HasSubstr("\"1.0e-3\\nV\" (a string)"));
}

TEST(ParseProfile, RejectsNegativeAndZeroGains) {
  EXPECT_THAT(error_of(edited("gain_N_m_per_V = 1.0e-3", "gain_N_m_per_V = -1.0e-3")),
              HasSubstr("channels.torque.gain_N_m_per_V = -0.001"));
  EXPECT_THAT(error_of(edited("gain_rad_per_V = 0.1", "gain_rad_per_V = 0")),
              HasSubstr("channels.strain.gain_rad_per_V = 0 (an integer)"));
}

TEST(ParseProfile, RejectsAnUnknownGeometryKind) {
  const std::string msg = error_of(edited("\"cone_plate\"", "\"couette\""));
  EXPECT_THAT(msg, HasSubstr("geometry.kind = \"couette\""));
  EXPECT_THAT(msg, HasSubstr("cone_plate"));
}

TEST(ParseProfile, RejectsANegativeTimeConstant) {
  EXPECT_THAT(error_of(edited("time_constant_s = 0.0", "time_constant_s = -0.001")),
              HasSubstr("channels.torque.time_constant_s = -0.001"));
}

TEST(ParseProfile, RejectsATypoedKeyAndListsTheExpectedOnes) {
  const std::string msg = error_of(edited("gain_N_m_per_V", "gain_Nm_per_V"));
  EXPECT_THAT(msg, HasSubstr("unknown key 'channels.torque.gain_Nm_per_V'"));
  EXPECT_THAT(msg, HasSubstr("gain_N_m_per_V"));
}

TEST(ParseProfile, RejectsAKeyOfTheOtherGeometry) {
  EXPECT_THAT(error_of(edited("cone_angle_rad = 0.1", "cone_angle_rad = 0.1\ngap_m = 0.001")),
              HasSubstr("geometry.gap_m"));
}

TEST(ParseProfile, ReportsTomlSyntaxErrorsWithLineAndColumn) {
  const std::string msg = error_of(edited("version = 3", "version = = 3"));
  EXPECT_THAT(msg, HasSubstr("lab/rig.toml:5:"));
  EXPECT_THAT(msg, HasSubstr("TOML syntax error"));
}

TEST(ParseProfile, RejectsBadDatesVersionsAndOffsets) {
  EXPECT_THAT(error_of(edited("2020-02-29", "\"2021-02-29\"")), HasSubstr("instrument.valid_from"));
  EXPECT_THAT(error_of(edited("version = 3", "version = 0")), HasSubstr("instrument.version = 0"));
  EXPECT_THAT(error_of(edited("offset_V = 0.25", "offset_V = \"automatic\"")),
              HasSubstr("channels.strain.offset_V = \"automatic\""));
  EXPECT_THAT(error_of(edited("radius_m = 0.0125", "radius_m = -0.0125")),
              HasSubstr("geometry.radius_m"));
  EXPECT_THAT(error_of(edited("cone_angle_rad = 0.1", "cone_angle_rad = 0.5")),
              HasSubstr("geometry.cone_angle_rad"));
}

TEST(ParseProfile, RejectsBadSolventModelsAndParameters) {
  EXPECT_THAT(error_of(std::string(kValid) + "[solvent]\nmodel = \"honey\"\n"),
              HasSubstr("solvent.model = \"honey\""));
  EXPECT_THAT(error_of(std::string(kValid) +
                       "[solvent]\nmodel = \"cheng\"\nglycerol_mass_fraction = 1.2\n"),
              HasSubstr("solvent.glycerol_mass_fraction"));
  EXPECT_THAT(error_of(std::string(kValid) + "[solvent]\nmodel = \"cheng\"\neta0_Pa_s = 1\n"),
              HasSubstr("unknown key 'solvent.eta0_Pa_s'"));
  EXPECT_THAT(error_of(std::string(kValid) + "[solvent]\nmodel = \"constant\"\n"),
              HasSubstr("missing key 'solvent.eta0_Pa_s'"));
}

TEST(ParseProfile, RejectsMixingTheVoltageAndDirectForms) {
  EXPECT_THAT(error_of(std::string(kValid) + "[channels.stress]\ncolumn = \"s\"\n"),
              HasSubstr("[channels.stress]"));
  const char* direct_with_gain = R"(
[instrument]
name = "d"
valid_from = 2020-01-01
[channels.stress]
column = "stress_Pa"
[channels.strain]
column = "strain"
gain_rad_per_V = 0.1
)";
  EXPECT_THAT(error_of(direct_with_gain), HasSubstr("channels.strain.gain_rad_per_V"));
}

TEST(SaveProfile, RoundTripsThroughLoadProfileExactly) {
  auto p = parse_profile(std::string(kValid) +
                             "[channels.time]\ncolumn = \"t [s]\"\n[solvent]\nmodel = \"vft\"\n"
                             "A_Pa_s = 1.234567890123e-4\nB_K = 1000\nT0_K = 150\n",
                         "rig.toml");
  ASSERT_TRUE(p) << p.error().message;
  p->derived_from = "shearrev calibrate \"run 1.csv\" \\ sha256 abc";
  p->description = "tab\there";
  const auto dir = shearrev::testing::scratch_dir("save_profile");
  const auto path = dir / "new.toml";
  ASSERT_TRUE(save_profile(*p, path));
  auto q = load_profile(path);
  ASSERT_TRUE(q) << q.error().message;
  EXPECT_EQ(q->name, p->name);
  EXPECT_EQ(q->valid_from, p->valid_from);
  EXPECT_EQ(q->version, p->version);
  EXPECT_EQ(q->derived_from, p->derived_from);
  EXPECT_EQ(q->description, p->description);
  EXPECT_EQ(q->torque.gain_N_m_per_V, p->torque.gain_N_m_per_V);  // exact: shortest round trip
  EXPECT_EQ(q->torque.offset.automatic, p->torque.offset.automatic);
  EXPECT_EQ(q->strain.offset.volts, p->strain.offset.volts);
  EXPECT_EQ(q->time_column, "t [s]");
  ASSERT_TRUE(q->solvent.has_value());
  EXPECT_EQ(q->solvent->A_Pa_s, 1.234567890123e-4);
  EXPECT_EQ(q->solvent->T0_K, 150.0);
  std::filesystem::remove_all(dir);
}

TEST(SaveProfile, RoundTripsTheDirectForm) {
  auto p = load_profile(bundled("direct_stress_strain.toml"));
  ASSERT_TRUE(p) << p.error().message;
  p->direct_channels.stress_offset_given = true;
  p->direct_channels.stress_offset = Offset{.automatic = false, .volts = -1.5};
  auto text = format_profile(*p);
  ASSERT_TRUE(text) << text.error().message;
  auto q = parse_profile(*text, "copy.toml");
  ASSERT_TRUE(q) << q.error().message << "\n" << *text;
  EXPECT_TRUE(q->direct);
  EXPECT_FALSE(q->has_geometry);
  EXPECT_TRUE(q->direct_channels.stress_offset_given);
  EXPECT_EQ(q->direct_channels.stress_offset.volts, -1.5);
}

TEST(SaveProfile, RefusesAnInvalidProfileAndLeavesNoFile) {
  InstrumentProfile p;
  p.name = "bad";
  p.valid_from = "2020-01-01";
  p.torque.column = "t";
  p.strain.column = "s";
  p.strain.gain_rad_per_V = 0.1;
  p.torque.gain_N_m_per_V = -1.0;
  const auto dir = shearrev::testing::scratch_dir("save_invalid");
  Status s = save_profile(p, dir / "bad.toml");
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("channels.torque.gain_N_m_per_V"));
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.toml"));
  std::filesystem::remove_all(dir);
}

TEST(LoadProfile, NamesAMissingFile) {
  auto p = load_profile("/nonexistent/dir/profile.toml");
  ASSERT_FALSE(p);
  EXPECT_THAT(p.error().message, HasSubstr("/nonexistent/dir/profile.toml"));
}

TEST(IsIsoDate, AcceptsRealDatesOnly) {
  EXPECT_TRUE(is_iso_date("2024-02-29"));
  EXPECT_FALSE(is_iso_date("2023-02-29"));
  EXPECT_FALSE(is_iso_date("2023-13-01"));
  EXPECT_FALSE(is_iso_date("2023-1-01"));
  EXPECT_FALSE(is_iso_date("20230101"));
}

}  // namespace
}  // namespace shearrev::calibration
