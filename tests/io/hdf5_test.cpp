// HDF5 in the shearrev.dataset.v1 layout: round trips, ReadOptions, and one test per layout
// violation. Bad files are made by writing a good one with write_hdf5 and then breaking it with
// the HDF5 C API, so each test changes exactly one thing.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "io/readers.hpp"
#include "test_paths.hpp"

namespace {
namespace fs = std::filesystem;
using shearrev::Block;
using shearrev::Channel;
using shearrev::Dataset;
using shearrev::ReadOptions;
using shearrev::TimeBase;
using ::testing::HasSubstr;
using ::testing::StartsWith;
namespace io = shearrev::io;

Channel make_channel(std::string name, std::string unit, std::vector<double> samples) {
  Channel c;
  c.name = std::move(name);
  c.unit = std::move(unit);
  c.count = samples.size();
  c.samples = std::move(samples);
  c.decoded = true;
  return c;
}

/// Two blocks: a uniformly sampled one and one with an explicit time channel; UTF-8 names,
/// properties at every level, an empty channel and an empty unit.
Dataset sample_dataset() {
  Dataset d;
  d.format = "tdms";
  d.path = "origin.tdms";
  d.properties.set("operator", "Zoë");
  d.properties.set("instrument", "MCR 702");
  d.properties.set("a/b.c", "keys may hold any character");

  Block uniform;
  uniform.name = "Messung 1 – γ̇ sweep";
  uniform.properties.set("temperature_K", "298.15");
  Channel stress = make_channel("Schubspannung τ", "Pa", {1.0, -2.5, 3.25, 1e-300, 1e300});
  stress.time_base = TimeBase{.t0_s = 0.5, .dt_s = 1e-3};
  stress.properties.set("gain", "2");
  stress.properties.set("NI_ChannelName", "ai0");
  Channel angle = make_channel("angle", "", {0.0, 0.1, 0.2, 0.3, 0.4});
  angle.time_base = TimeBase{.t0_s = 0.5, .dt_s = 1e-3};
  Channel empty = make_channel("empty", "V", {});
  uniform.channels = {stress, angle, empty};

  Block explicit_time;
  explicit_time.name = "step 2";
  Channel time = make_channel("time", "s", {0.0, 0.1, 0.25, 0.5});
  Channel strain = make_channel("strain", "1", {0.0, 0.01, 0.02, 0.04});
  strain.time_channel = "time";
  Channel rate = make_channel("rate", "1/s", {1.0, 1.0, 2.0, 2.0});
  rate.time_channel = "time";
  explicit_time.channels = {time, strain, rate};

  d.blocks = {uniform, explicit_time};
  return d;
}

void expect_same_properties(const shearrev::Properties& a, const shearrev::Properties& b) {
  EXPECT_EQ(a.entries(), b.entries());
}

/// Opens an existing file read-write, runs `edit` on it, closes it.
void edit_file(const fs::path& path, const std::function<void(hid_t)>& edit) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0) << path;
  edit(file);
  ASSERT_GE(H5Fclose(file), 0);
}

void write_string_attribute(hid_t object, const char* name, const char* value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(attr, 0);
  ASSERT_GE(H5Awrite(attr, type, &value), 0);
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

/// Replaces /blocks/000/c000 by a dataset of `type` and `dims`, with valid name/unit attributes.
void replace_first_channel(hid_t file, hid_t type, const std::vector<hsize_t>& dims,
                           const void* data) {
  ASSERT_GE(H5Ldelete(file, "/blocks/000/c000", H5P_DEFAULT), 0);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t dset =
      H5Dcreate2(file, "/blocks/000/c000", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(dset, 0);
  ASSERT_GE(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), 0);
  write_string_attribute(dset, "name", "replaced");
  write_string_attribute(dset, "unit", "Pa");
  H5Dclose(dset);
  H5Sclose(space);
}

class Hdf5Test : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = shearrev::testing::scratch_dir(
        std::string("hdf5_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    path_ = dir_ / "x.h5";
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Writes sample_dataset(), applies `edit`, and returns the read error message.
  std::string error_after(const std::function<void(hid_t)>& edit) {
    const auto written = io::write_hdf5(sample_dataset(), path_);
    EXPECT_TRUE(written) << written.error().message;
    edit_file(path_, edit);
    auto read = io::read_hdf5(path_);
    if (read) {
      ADD_FAILURE() << "the broken file was read without an error";
      return "";
    }
    const std::string message = read.error().message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "error messages are one line";
    EXPECT_THAT(message, StartsWith(path_.string() + ": "));
    return message;
  }

  fs::path dir_;
  fs::path path_;
};

TEST_F(Hdf5Test, RoundTripKeepsBlocksPropertiesTimeBasesAndUtf8Names) {
  const Dataset original = sample_dataset();
  ASSERT_TRUE(io::write_hdf5(original, path_));
  auto read = io::read_hdf5(path_);
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_EQ(read->format, "hdf5");
  EXPECT_EQ(read->path, path_.string());
  expect_same_properties(read->properties, original.properties);
  ASSERT_EQ(read->blocks.size(), original.blocks.size());
  for (std::size_t b = 0; b < original.blocks.size(); ++b) {
    const Block& want = original.blocks[b];
    const Block& got = read->blocks[b];
    EXPECT_EQ(got.name, want.name);
    expect_same_properties(got.properties, want.properties);
    ASSERT_EQ(got.channels.size(), want.channels.size());
    for (std::size_t c = 0; c < want.channels.size(); ++c) {
      const Channel& w = want.channels[c];
      const Channel& g = got.channels[c];
      SCOPED_TRACE(w.name);
      EXPECT_EQ(g.name, w.name);
      EXPECT_EQ(g.unit, w.unit);
      EXPECT_EQ(g.count, w.samples.size());
      EXPECT_TRUE(g.decoded);
      // float64 on disk and in memory: the values must come back bit for bit.
      EXPECT_EQ(g.samples, w.samples);
      ASSERT_EQ(g.time_base.has_value(), w.time_base.has_value());
      if (w.time_base) {
        EXPECT_EQ(g.time_base->t0_s, w.time_base->t0_s);
        EXPECT_EQ(g.time_base->dt_s, w.time_base->dt_s);
      }
      EXPECT_EQ(g.time_channel, w.time_channel);
      expect_same_properties(g.properties, w.properties);
    }
  }
}

TEST_F(Hdf5Test, ReadAnyDetectsHdf5FromTheSignatureWhateverTheExtension) {
  const fs::path odd = dir_ / "data.bin";
  ASSERT_TRUE(io::write_hdf5(sample_dataset(), odd));
  auto read = io::read_any(odd);
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_EQ(read->format, "hdf5");
  EXPECT_EQ(read->blocks.size(), 2U);
}

TEST_F(Hdf5Test, ManyBlocksKeepTheirOrder) {
  Dataset d;
  for (int b = 0; b < 1005; ++b) {
    Block block;
    block.name = "b" + std::to_string(b);
    d.blocks.push_back(block);
  }
  ASSERT_TRUE(io::write_hdf5(d, path_));
  auto read = io::read_hdf5(path_);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->blocks.size(), 1005U);
  for (int b = 0; b < 1005; ++b) EXPECT_EQ(read->blocks[b].name, "b" + std::to_string(b));
}

TEST_F(Hdf5Test, ReadsOnlyRequestedChannelsAndTheTimeChannelsTheyUse) {
  ASSERT_TRUE(io::write_hdf5(sample_dataset(), path_));
  auto read = io::read_hdf5(path_, ReadOptions{.channels = {"STRAIN"}});
  ASSERT_TRUE(read) << read.error().message;
  const Block& uniform = read->blocks[0];
  for (const Channel& c : uniform.channels) {
    EXPECT_FALSE(c.decoded) << c.name;
    EXPECT_TRUE(c.samples.empty()) << c.name;
  }
  EXPECT_EQ(uniform.channels[0].count, 5U);
  const Block& explicit_time = read->blocks[1];
  EXPECT_TRUE(explicit_time.find_channel("strain")->decoded);
  EXPECT_EQ(explicit_time.find_channel("strain")->samples.size(), 4U);
  EXPECT_TRUE(explicit_time.find_channel("time")->decoded) << "time channel of a requested one";
  EXPECT_FALSE(explicit_time.find_channel("rate")->decoded);
  EXPECT_EQ(explicit_time.find_channel("rate")->count, 4U);
}

TEST_F(Hdf5Test, MetadataOnlyReadsCountsButNoSamples) {
  ASSERT_TRUE(io::write_hdf5(sample_dataset(), path_));
  auto read = io::read_hdf5(path_, ReadOptions{.metadata_only = true});
  ASSERT_TRUE(read) << read.error().message;
  for (const Block& block : read->blocks) {
    for (const Channel& c : block.channels) {
      EXPECT_FALSE(c.decoded) << c.name;
      EXPECT_TRUE(c.samples.empty()) << c.name;
    }
  }
  EXPECT_EQ(read->blocks[0].channels[0].count, 5U);
  EXPECT_EQ(read->blocks[0].channels[2].count, 0U);
  EXPECT_EQ(read->blocks[1].channels[1].time_channel, "time");
  ASSERT_TRUE(read->blocks[0].channels[0].time_base.has_value());
  EXPECT_EQ(read->blocks[0].channels[0].time_base->dt_s, 1e-3);
}

TEST_F(Hdf5Test, AcceptsIntegerChunkedCompressedDatasetsAndFixedLengthStrings) {
  ASSERT_TRUE(io::write_hdf5(sample_dataset(), path_));
  edit_file(path_, [](hid_t file) {
    ASSERT_GE(H5Ldelete(file, "/blocks/000/c000", H5P_DEFAULT), 0);
    const hsize_t n = 1000;
    const hsize_t chunk = 128;
    std::vector<std::int32_t> values(n);
    for (hsize_t k = 0; k < n; ++k) values[k] = static_cast<std::int32_t>(k) - 500;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 1, &chunk);
    H5Pset_deflate(dcpl, 6);
    const hid_t dset =
        H5Dcreate2(file, "/blocks/000/c000", H5T_STD_I32BE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    ASSERT_GE(dset, 0);
    ASSERT_GE(H5Dwrite(dset, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0);
    // Fixed-length, space-padded strings, as some writers produce.
    const hid_t fixed = H5Tcopy(H5T_C_S1);
    H5Tset_size(fixed, 8);
    H5Tset_strpad(fixed, H5T_STR_SPACEPAD);
    const hid_t scalar = H5Screate(H5S_SCALAR);
    const hid_t name = H5Acreate2(dset, "name", fixed, scalar, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(H5Awrite(name, fixed, "counts  "), 0);
    const hid_t unit = H5Acreate2(dset, "unit", fixed, scalar, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(H5Awrite(unit, fixed, "1       "), 0);
    H5Aclose(unit);
    H5Aclose(name);
    H5Sclose(scalar);
    H5Tclose(fixed);
    H5Dclose(dset);
    H5Pclose(dcpl);
    H5Sclose(space);
  });
  auto read = io::read_hdf5(path_);
  ASSERT_TRUE(read) << read.error().message;
  const Channel& c = read->blocks[0].channels[0];
  EXPECT_EQ(c.name, "counts");
  EXPECT_EQ(c.unit, "1");
  ASSERT_EQ(c.samples.size(), 1000U);
  EXPECT_EQ(c.samples[0], -500.0);
  EXPECT_EQ(c.samples[999], 499.0);
}

TEST_F(Hdf5Test, StoresChosenChannelsAsFloat32OrUint8WithShuffleAndDeflate) {
  Dataset d;
  d.format = "test";
  Block b;
  b.name = "trace";
  std::vector<double> stress(100000), flags(100000);
  for (std::size_t i = 0; i < stress.size(); ++i) {
    stress[i] = 0.037 * std::round(1000.0 * std::sin(1e-3 * static_cast<double>(i)));  // an ADC
    flags[i] = (i % 7 == 0) ? 1.0 : 0.0;
  }
  b.channels.push_back(shearrev::make_channel("stress_Pa", stress, "Pa"));
  b.channels.push_back(shearrev::make_channel("masked", flags, "1"));
  for (auto& c : b.channels) c.time_base = shearrev::TimeBase{0.0, 1e-4};
  d.blocks.push_back(b);
  const io::Hdf5WriteOptions options{
      .float32_channels = {"stress_Pa"}, .uint8_channels = {"masked"}, .deflate_level = 1};
  ASSERT_TRUE(io::write_hdf5(d, path_, options));
  auto back = io::read_hdf5(path_);
  ASSERT_TRUE(back) << back.error().message;
  const Channel& s32 = back->blocks[0].channels[0];
  const Channel& m8 = back->blocks[0].channels[1];
  for (std::size_t i = 0; i < stress.size(); ++i) {
    // float32 rounds to 2^-24 relative: far below the 0.037 Pa step.
    ASSERT_NEAR(s32.samples[i], stress[i], 1e-6 * std::abs(stress[i]) + 1e-12) << i;
    ASSERT_EQ(m8.samples[i], flags[i]) << i;
  }
  ASSERT_TRUE(m8.time_base.has_value());
  // The types on disk are the ones asked for; the compressed file is far below float64's size.
  const hid_t file = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t c0 = H5Dopen2(file, "/blocks/000/c000", H5P_DEFAULT);
  const hid_t c1 = H5Dopen2(file, "/blocks/000/c001", H5P_DEFAULT);
  const hid_t t0 = H5Dget_type(c0), t1 = H5Dget_type(c1);
  EXPECT_EQ(H5Tget_size(t0), 4u);
  EXPECT_EQ(H5Tget_class(t0), H5T_FLOAT);
  EXPECT_EQ(H5Tget_size(t1), 1u);
  EXPECT_EQ(H5Tget_class(t1), H5T_INTEGER);
  H5Tclose(t0);
  H5Tclose(t1);
  H5Dclose(c0);
  H5Dclose(c1);
  H5Fclose(file);
  EXPECT_LT(fs::file_size(path_), 8u * 2u * stress.size() / 3u);
}

// Issue 16: a flag channel handed to the writer as bytes (no float64 copy) gives the file its
// doubles would give, byte for byte apart from HDF5's object times, and reads back the same.
TEST_F(Hdf5Test, WritesAUint8ChannelGivenAsBytesAsItWouldFromTheSameSamplesAsDoubles) {
  std::vector<std::uint8_t> bytes(50000);
  std::vector<double> doubles(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    bytes[i] = static_cast<std::uint8_t>((i * 37) % 256);
    doubles[i] = bytes[i];
  }
  const auto dataset = [&](bool as_bytes) {
    Dataset d;
    d.format = "test";
    Block b;
    b.name = "trace";
    Channel c = shearrev::make_channel("masked", as_bytes ? std::vector<double>{} : doubles, "1");
    c.count = bytes.size();
    c.time_base = shearrev::TimeBase{0.5, 1e-4};
    b.channels.push_back(c);
    d.blocks.push_back(b);
    return d;
  };
  io::Hdf5WriteOptions from_bytes{.uint8_channels = {"masked"}};
  from_bytes.uint8_samples.emplace_back("masked", bytes);
  ASSERT_TRUE(io::write_hdf5(dataset(true), path_, from_bytes));
  auto a = io::read_hdf5(path_);
  ASSERT_TRUE(a) << a.error().message;
  const fs::path other = path_.string() + ".doubles.h5";
  ASSERT_TRUE(
      io::write_hdf5(dataset(false), other, io::Hdf5WriteOptions{.uint8_channels = {"masked"}}));
  auto b = io::read_hdf5(other);
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(a->blocks[0].channels[0].samples, doubles);
  EXPECT_EQ(b->blocks[0].channels[0].samples, doubles);
  EXPECT_EQ(a->blocks[0].channels[0].time_base->t0_s, 0.5);
  EXPECT_EQ(fs::file_size(path_), fs::file_size(other));
  fs::remove(other);
  // Bytes for a channel that is not stored as uint8, or a count that does not match: refused.
  io::Hdf5WriteOptions not_listed;
  not_listed.uint8_samples.emplace_back("masked", bytes);
  auto r = io::write_hdf5(dataset(true), path_, not_listed);
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("is given as bytes but is not in uint8_channels"));
  io::Hdf5WriteOptions short_bytes{.uint8_channels = {"masked"}};
  short_bytes.uint8_samples.emplace_back("masked", std::span<const std::uint8_t>(bytes).first(10));
  auto s = io::write_hdf5(dataset(true), path_, short_bytes);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("expected no samples and a count equal to the bytes"));
}

TEST_F(Hdf5Test, RefusesUint8ForSamplesThatAreNotWholeBytes) {
  Dataset d = sample_dataset();
  const std::string name = d.blocks[0].channels[0].name;
  auto r = io::write_hdf5(d, path_, io::Hdf5WriteOptions{.uint8_channels = {name}});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("expected a whole number 0..255"), std::string::npos)
      << r.error().message;
  EXPECT_FALSE(fs::exists(path_));
  auto level = io::write_hdf5(d, path_, io::Hdf5WriteOptions{.deflate_level = 12});
  ASSERT_FALSE(level);
  EXPECT_NE(level.error().message.find("deflate level 12"), std::string::npos);
}

TEST_F(Hdf5Test, RejectsAFileWithoutTheLayoutAttribute) {
  const std::string message =
      error_after([](hid_t file) { ASSERT_GE(H5Adelete(file, "shearrev_layout"), 0); });
  EXPECT_THAT(message, HasSubstr(": /: attribute 'shearrev_layout' is missing; expected"));
  EXPECT_THAT(message, HasSubstr("shearrev.dataset.v1"));
}

TEST_F(Hdf5Test, RejectsAnotherLayoutVersion) {
  const std::string message = error_after([](hid_t file) {
    ASSERT_GE(H5Adelete(file, "shearrev_layout"), 0);
    write_string_attribute(file, "shearrev_layout", "shearrev.dataset.v9");
  });
  EXPECT_THAT(message, HasSubstr("'shearrev.dataset.v9'; expected 'shearrev.dataset.v1'"));
}

TEST_F(Hdf5Test, RejectsATwoDimensionalDataset) {
  const std::vector<double> values(6, 1.0);
  const std::string message = error_after([&](hid_t file) {
    replace_first_channel(file, H5T_NATIVE_DOUBLE, {2, 3}, values.data());
  });
  EXPECT_THAT(message, HasSubstr("/blocks/000/c000: dataset has 2 dimensions (2 x 3); expected a "
                                 "1-D dataset"));
}

TEST_F(Hdf5Test, RejectsAStringDataset) {
  const char* values[2] = {"a", "b"};
  const std::string message = error_after([&](hid_t file) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    replace_first_channel(file, type, {2}, values);
    H5Tclose(type);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/000/c000: dataset holds string values; expected integer "
                                 "or floating-point numbers"));
}

TEST_F(Hdf5Test, RejectsAMissingUnitNamingTheFileAndTheObject) {
  const std::string message = error_after([](hid_t file) {
    ASSERT_GE(H5Adelete_by_name(file, "/blocks/000/c001", "unit", H5P_DEFAULT), 0);
  });
  EXPECT_EQ(message,
            path_.string() + ": /blocks/000/c001: attribute 'unit' is missing; expected a string");
}

TEST_F(Hdf5Test, RejectsANumericUnit) {
  const std::string message = error_after([](hid_t file) {
    ASSERT_GE(H5Adelete_by_name(file, "/blocks/001/c000", "unit", H5P_DEFAULT), 0);
    const hid_t dset = H5Dopen2(file, "/blocks/001/c000", H5P_DEFAULT);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(dset, "unit", H5T_NATIVE_INT, space, H5P_DEFAULT, H5P_DEFAULT);
    const int one = 1;
    ASSERT_GE(H5Awrite(attr, H5T_NATIVE_INT, &one), 0);
    H5Aclose(attr);
    H5Sclose(space);
    H5Dclose(dset);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/001/c000: attribute 'unit' holds integer values; "
                                 "expected a string"));
}

TEST_F(Hdf5Test, RejectsAMissingChannelName) {
  const std::string message = error_after([](hid_t file) {
    ASSERT_GE(H5Adelete_by_name(file, "/blocks/000/c002", "name", H5P_DEFAULT), 0);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/000/c002: attribute 'name' is missing"));
}

TEST_F(Hdf5Test, RejectsAnIntervalWithoutAStartTime) {
  const std::string message = error_after([](hid_t file) {
    ASSERT_GE(H5Adelete_by_name(file, "/blocks/000/c000", "t0_s", H5P_DEFAULT), 0);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/000/c000: attribute 't0_s' is missing; expected both"));
}

TEST_F(Hdf5Test, RejectsANonPositiveSamplingInterval) {
  const std::string message = error_after([](hid_t file) {
    // (H5Aopen_by_name + H5Awrite fails in libhdf5 1.10.8: open the dataset first.)
    const hid_t dset = H5Dopen2(file, "/blocks/000/c001", H5P_DEFAULT);
    const hid_t attr = H5Aopen(dset, "dt_s", H5P_DEFAULT);
    const double zero = 0.0;
    EXPECT_GE(H5Awrite(attr, H5T_NATIVE_DOUBLE, &zero), 0);
    H5Aclose(attr);
    H5Dclose(dset);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/000/c001: attribute 'dt_s' is 0; expected a finite "
                                 "sampling interval > 0 s"));
}

TEST_F(Hdf5Test, RejectsATimeChannelThatIsNotInTheBlock) {
  const std::string message = error_after([](hid_t file) {
    const hid_t dset = H5Dopen2(file, "/blocks/001/c002", H5P_DEFAULT);
    ASSERT_GE(H5Adelete(dset, "time_channel"), 0);
    write_string_attribute(dset, "time_channel", "clock");
    H5Dclose(dset);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/001/c002: attribute 'time_channel' is 'clock'; expected "
                                 "the name of a channel in this block"));
}

TEST_F(Hdf5Test, RejectsAnAttributeTheLayoutDoesNotHave) {
  const std::string message = error_after([](hid_t file) {
    const hid_t dset = H5Dopen2(file, "/blocks/000/c001", H5P_DEFAULT);
    write_string_attribute(dset, "dt", "0.001");
    H5Dclose(dset);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/000/c001: attribute 'dt' is not part of "
                                 "shearrev.dataset.v1"));
}

TEST_F(Hdf5Test, KeepsTheErrorOnOneLineWhenANameHoldsALineBreak) {
  // Found by fuzz_hdf5: names from the file go into the message and are escaped.
  const std::string message = error_after([](hid_t file) {
    const hid_t dset = H5Dopen2(file, "/blocks/000/c001", H5P_DEFAULT);
    write_string_attribute(dset, "bad\nname", "x");
    H5Dclose(dset);
  });
  EXPECT_THAT(message, HasSubstr("attribute 'bad\\x0aname' is not part of"));
}

TEST_F(Hdf5Test, RejectsAnUnexpectedObjectInABlock) {
  const std::string message = error_after([](hid_t file) {
    const hid_t group =
        H5Gcreate2(file, "/blocks/001/extra", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(group, 0);
    H5Gclose(group);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/001: unexpected object 'extra'"));
}

TEST_F(Hdf5Test, RejectsADatasetWhereABlockGroupBelongs) {
  const std::string message = error_after([](hid_t file) {
    const hsize_t n = 1;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t dset = H5Dcreate2(file, "/blocks/002", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT,
                                  H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(dset, 0);
    H5Dclose(dset);
    H5Sclose(space);
  });
  EXPECT_THAT(message, HasSubstr("/blocks/002: is a dataset; expected a block group"));
}

TEST_F(Hdf5Test, RejectsAMissingBlocksGroup) {
  const std::string message =
      error_after([](hid_t file) { ASSERT_GE(H5Ldelete(file, "/blocks", H5P_DEFAULT), 0); });
  EXPECT_THAT(message, HasSubstr("/blocks: group is missing"));
}

TEST_F(Hdf5Test, RejectsATruncatedFile) {
  ASSERT_TRUE(io::write_hdf5(sample_dataset(), path_));
  fs::resize_file(path_, fs::file_size(path_) / 2);
  auto read = io::read_hdf5(path_);
  ASSERT_FALSE(read);
  EXPECT_THAT(read.error().message, StartsWith(path_.string() + ": "));
}

TEST_F(Hdf5Test, RejectsATextFileSayingWhatWasExpected) {
  std::ofstream(path_) << "time,stress\n0,1\n";
  auto read = io::read_hdf5(path_);
  ASSERT_FALSE(read);
  EXPECT_THAT(read.error().message, StartsWith(path_.string() + ": cannot open as HDF5"));
  EXPECT_THAT(read.error().message, HasSubstr("expected an HDF5 file"));
}

TEST_F(Hdf5Test, ReportsAMissingFile) {
  auto read = io::read_hdf5(dir_ / "absent.h5");
  ASSERT_FALSE(read);
  EXPECT_EQ(read.error().code, shearrev::ErrorCode::kNotFound);
  EXPECT_THAT(read.error().message, HasSubstr("absent.h5: no such file"));
}

TEST_F(Hdf5Test, WriteRefusesUndecodedChannelsAndLeavesNoFile) {
  Dataset d = sample_dataset();
  d.blocks[0].channels[0].samples.clear();
  d.blocks[0].channels[0].decoded = false;
  const auto status = io::write_hdf5(d, path_);
  ASSERT_FALSE(status);
  EXPECT_THAT(status.error().message, HasSubstr("were not decoded"));
  EXPECT_FALSE(fs::exists(path_));
}

TEST_F(Hdf5Test, WriteIntoAMissingDirectoryFailsAndLeavesNothing) {
  const fs::path target = dir_ / "no" / "such" / "dir" / "out.h5";
  const auto status = io::write_hdf5(sample_dataset(), target);
  ASSERT_FALSE(status);
  EXPECT_THAT(status.error().message, HasSubstr(target.string()));
  EXPECT_FALSE(fs::exists(dir_ / "no"));
}

TEST_F(Hdf5Test, WriteReplacesAnExistingFileCompletely) {
  ASSERT_TRUE(io::write_hdf5(sample_dataset(), path_));
  Dataset small;
  small.format = "csv";
  Block block;
  block.name = "only";
  block.channels.push_back(make_channel("x", "m", {42.0}));
  small.blocks.push_back(block);
  ASSERT_TRUE(io::write_hdf5(small, path_));
  auto read = io::read_hdf5(path_);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->blocks.size(), 1U);
  EXPECT_EQ(read->blocks[0].channels[0].samples, std::vector<double>{42.0});
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().filename(), "x.h5") << "no temporary file is left behind";
  }
}

}  // namespace
