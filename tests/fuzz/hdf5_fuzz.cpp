// Fuzzes the shearrev.dataset.v1 layout checks of read_hdf5 (lib/io/hdf5_io.cpp).
//
// Structure-aware: libhdf5 1.10 itself is not robust against arbitrary bytes (its superblock and
// B-tree decoders have known crashes on crafted files, not our code), so feeding raw bytes would
// mostly fuzz libhdf5. Instead the input bytes *describe* a file: which root attributes exist and
// with which types and values, how /blocks and the block groups are named, which objects are
// groups or datasets, each dataset's type, rank, extents, storage layout and whether its data was
// written, and every channel attribute (missing, wrong type, several values, NaN, negative dt,
// dangling time_channel, unknown names). The file is written with the HDF5 API and read back with
// read_hdf5 under fuzzed ReadOptions. Checked invariants:
//   - no crash, no sanitizer report, no exception;
//   - an error is one line that starts with the file name;
//   - a success is self-consistent: decoded channels hold `count` samples, undecoded ones none,
//     every time_channel names a channel of its block, every uniform dt is finite and > 0.
// Set SHEARREV_FUZZ_HDF5_RAW=1 to instead write the input bytes as the file (fuzzes libhdf5).
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "io/readers.hpp"

namespace {

std::string file_path() {
  static const std::string path = [] {
    const char* dir = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    return std::string(dir) + "/shearrev_fuzz_hdf5_" + std::to_string(::getpid()) + ".h5";
  }();
  return path;
}

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "invariant broken: %s: %s\n", what, detail.c_str());
  std::abort();
}

class FileBuilder {
 public:
  explicit FileBuilder(FuzzedDataProvider& fdp) : fdp_(fdp) {}

  void build(hid_t file) {
    const hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
    switch (fdp_.ConsumeIntegralInRange(0, 7)) {
      case 0:
        break;  // missing layout attribute
      case 1:
        string_attribute(root, "shearrev_layout", "shearrev.dataset.v0");
        break;
      case 2:
        number_attribute(root, "shearrev_layout", 1.0);
        break;
      case 3:
        fixed_string_attribute(root, "shearrev_layout", "shearrev.dataset.v1");
        break;
      case 4:
        string_array_attribute(root, "shearrev_layout");
        break;
      default:
        string_attribute(root, "shearrev_layout", "shearrev.dataset.v1");
        break;
    }
    if (fdp_.ConsumeProbability<float>() < 0.9f) fuzzed_attribute(root, "format_of_origin");
    extra_attributes(root);
    switch (fdp_.ConsumeIntegralInRange(0, 9)) {
      case 0:
        break;  // no /blocks
      case 1:
        dataset(root, "blocks");
        break;
      case 2:
        H5Lcreate_soft("/nowhere", root, "blocks", H5P_DEFAULT, H5P_DEFAULT);
        break;
      default: {
        const hid_t blocks = H5Gcreate2(root, "blocks", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        const int n = fdp_.ConsumeIntegralInRange(0, 3);
        for (int b = 0; b < n; ++b) block(blocks, b);
        H5Gclose(blocks);
      }
    }
    if (fdp_.ConsumeBool()) {
      const hid_t extra = H5Gcreate2(root, "provenance", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      H5Gclose(extra);
    }
    H5Gclose(root);
  }

 private:
  std::string index_name(const char* prefix, int index) {
    switch (fdp_.ConsumeIntegralInRange(0, 9)) {
      case 0:
        return fdp_.ConsumeRandomLengthString(6);
      case 1:
        return std::string(prefix) + std::to_string(index);  // unpadded, still valid
      case 2:
        return std::string(prefix) + "000";  // maybe a duplicate index
      case 3:
        return std::string(prefix) + "-1";
      default: {
        char name[16];
        std::snprintf(name, sizeof name, "%s%03d", prefix, index);
        return name;
      }
    }
  }

  void block(hid_t blocks, int index) {
    const std::string name = index_name("", index);
    if (fdp_.ConsumeProbability<float>() < 0.1f) {
      dataset(blocks, name.c_str());
      return;
    }
    const hid_t group = H5Gcreate2(blocks, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (group < 0) return;
    if (fdp_.ConsumeProbability<float>() < 0.9f) fuzzed_attribute(group, "name");
    extra_attributes(group);
    const int n = fdp_.ConsumeIntegralInRange(0, 4);
    for (int c = 0; c < n; ++c) channel(group, c, n);
    H5Gclose(group);
  }

  void channel(hid_t group, int index, int count) {
    const std::string name = index_name("c", index);
    if (fdp_.ConsumeProbability<float>() < 0.05f) {
      const hid_t sub = H5Gcreate2(group, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      if (sub >= 0) H5Gclose(sub);
      return;
    }
    const hid_t dset = dataset(group, name.c_str());
    if (dset < 0) return;
    if (fdp_.ConsumeProbability<float>() < 0.9f) {
      string_attribute(dset, "name", "ch" + std::to_string(index));
    } else {
      fuzzed_attribute(dset, "name");
    }
    if (fdp_.ConsumeProbability<float>() < 0.9f) fuzzed_attribute(dset, "unit");
    const int time = fdp_.ConsumeIntegralInRange(0, 5);
    if (time == 1 || time == 2 || time == 4) number_or_fuzzed(dset, "t0_s");
    if (time == 1 || time == 3 || time == 4) number_or_fuzzed(dset, "dt_s");
    if (time == 5 || fdp_.ConsumeProbability<float>() < 0.1f) {
      if (fdp_.ConsumeBool()) {
        string_attribute(dset, "time_channel",
                         "ch" + std::to_string(fdp_.ConsumeIntegralInRange(0, count)));
      } else {
        fuzzed_attribute(dset, "time_channel");
      }
    }
    extra_attributes(dset);
    H5Dclose(dset);
  }

  /// Creates a dataset of fuzzed type, shape and storage; returns it open (or -1).
  hid_t dataset(hid_t parent, const char* name) {
    hid_t type = -1;
    bool numeric = true;
    switch (fdp_.ConsumeIntegralInRange(0, 11)) {
      case 0:
        type = H5Tcopy(H5T_IEEE_F32LE);
        break;
      case 1:
        type = H5Tcopy(H5T_IEEE_F64BE);
        break;
      case 2:
        type = H5Tcopy(H5T_STD_I8LE);
        break;
      case 3:
        type = H5Tcopy(H5T_STD_U16BE);
        break;
      case 4:
        type = H5Tcopy(H5T_STD_I32LE);
        break;
      case 5:
        type = H5Tcopy(H5T_STD_U64LE);
        break;
      case 6:
        type = H5Tcopy(H5T_C_S1);
        H5Tset_size(type, 4);
        numeric = false;
        break;
      case 7:
        type = H5Tcreate(H5T_COMPOUND, 16);
        H5Tinsert(type, "a", 0, H5T_NATIVE_DOUBLE);
        H5Tinsert(type, "b", 8, H5T_NATIVE_DOUBLE);
        numeric = false;
        break;
      case 8:
        type = H5Tenum_create(H5T_NATIVE_INT);
        {
          int v = 0;
          H5Tenum_insert(type, "zero", &v);
        }
        numeric = false;
        break;
      default:
        type = H5Tcopy(H5T_IEEE_F64LE);
        break;
    }
    const int rank =
        fdp_.ConsumeProbability<float>() < 0.8f ? 1 : fdp_.ConsumeIntegralInRange(0, 3);
    hsize_t dims[3] = {0, 0, 0};
    hsize_t points = 1;
    for (int d = 0; d < rank; ++d) {
      dims[d] = fdp_.ConsumeIntegralInRange<hsize_t>(0, 40);
      points *= dims[d];
    }
    const hid_t space = rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(rank, dims, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const int layout = fdp_.ConsumeIntegralInRange(0, 3);
    if (layout == 1 && rank > 0 && points > 0) {
      hsize_t chunk[3] = {1, 1, 1};
      for (int d = 0; d < rank; ++d) chunk[d] = fdp_.ConsumeIntegralInRange<hsize_t>(1, dims[d]);
      H5Pset_chunk(dcpl, rank, chunk);
      if (fdp_.ConsumeBool()) H5Pset_deflate(dcpl, 1);
    } else if (layout == 2) {
      H5Pset_layout(dcpl, H5D_COMPACT);
    }
    const hid_t dset = H5Dcreate2(parent, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (dset >= 0 && points > 0 && fdp_.ConsumeProbability<float>() < 0.9f) {
      if (numeric) {
        std::vector<double> values(points);
        for (auto& v : values) v = fdp_.ConsumeFloatingPoint<double>();
        H5Dwrite(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
      } else {
        std::vector<unsigned char> zeros(points * H5Tget_size(type), 0);
        H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
      }
    }
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Tclose(type);
    return dset;
  }

  void extra_attributes(hid_t object) {
    const int n = fdp_.ConsumeIntegralInRange(0, 3);
    for (int k = 0; k < n; ++k) {
      std::string name = fdp_.ConsumeRandomLengthString(8);
      if (fdp_.ConsumeProbability<float>() < 0.7f) name = "prop:" + name;
      fuzzed_attribute(object, name.c_str());
    }
  }

  void number_or_fuzzed(hid_t object, const char* name) {
    if (fdp_.ConsumeProbability<float>() < 0.8f) {
      number_attribute(object, name, fdp_.ConsumeFloatingPoint<double>());
    } else {
      fuzzed_attribute(object, name);
    }
  }

  void fuzzed_attribute(hid_t object, const char* name) {
    switch (fdp_.ConsumeIntegralInRange(0, 9)) {
      case 0:
        number_attribute(object, name, fdp_.ConsumeFloatingPoint<double>());
        break;
      case 1:
        fixed_string_attribute(object, name, fdp_.ConsumeRandomLengthString(12));
        break;
      case 2:
        string_array_attribute(object, name);
        break;
      case 3: {
        const hid_t space = H5Screate(H5S_NULL);
        const hid_t attr =
            H5Acreate2(object, name, H5T_NATIVE_INT, space, H5P_DEFAULT, H5P_DEFAULT);
        if (attr >= 0) H5Aclose(attr);
        H5Sclose(space);
        break;
      }
      default:
        string_attribute(object, name, fdp_.ConsumeRandomLengthString(12));
        break;
    }
  }

  static void string_attribute(hid_t object, const char* name, const std::string& value) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    H5Tset_cset(type, H5T_CSET_UTF8);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    const char* text = value.c_str();
    if (attr >= 0) {
      H5Awrite(attr, type, &text);
      H5Aclose(attr);
    }
    H5Sclose(space);
    H5Tclose(type);
  }

  static void fixed_string_attribute(hid_t object, const char* name, const std::string& value) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, value.empty() ? 1 : value.size());
    H5Tset_strpad(type, value.size() % 2 == 0 ? H5T_STR_NULLPAD : H5T_STR_SPACEPAD);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    std::string buffer = value.empty() ? std::string(1, '\0') : value;
    if (attr >= 0) {
      H5Awrite(attr, type, buffer.data());
      H5Aclose(attr);
    }
    H5Sclose(space);
    H5Tclose(type);
  }

  static void string_array_attribute(hid_t object, const char* name) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hsize_t two = 2;
    const hid_t space = H5Screate_simple(1, &two, nullptr);
    const hid_t attr = H5Acreate2(object, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    const char* values[2] = {"a", "b"};
    if (attr >= 0) {
      H5Awrite(attr, type, values);
      H5Aclose(attr);
    }
    H5Sclose(space);
    H5Tclose(type);
  }

  static void number_attribute(hid_t object, const char* name, double value) {
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate2(object, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    if (attr >= 0) {
      H5Awrite(attr, H5T_NATIVE_DOUBLE, &value);
      H5Aclose(attr);
    }
    H5Sclose(space);
  }

  FuzzedDataProvider& fdp_;
};

void check_result(const shearrev::Expected<shearrev::Dataset>& result, const std::string& path) {
  if (!result) {
    const std::string& message = result.error().message;
    if (message.rfind(path + ": ", 0) != 0) fail("error does not start with the file", message);
    if (message.find('\n') != std::string::npos) fail("error is not one line", message);
    return;
  }
  for (const auto& block : result->blocks) {
    for (const auto& channel : block.channels) {
      if (channel.decoded && channel.samples.size() != channel.count) {
        fail("decoded channel has the wrong sample count", channel.name);
      }
      if (!channel.decoded && !channel.samples.empty())
        fail("undecoded channel has samples", channel.name);
      if (!channel.time_channel.empty() && block.find_channel(channel.time_channel) == nullptr) {
        fail("dangling time channel", channel.time_channel);
      }
      if (channel.time_base &&
          (!std::isfinite(channel.time_base->dt_s) || !(channel.time_base->dt_s > 0.0) ||
           !std::isfinite(channel.time_base->t0_s))) {
        fail("invalid time base accepted", channel.name);
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool raw = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    // Speed, not semantics: libhdf5 callocs its ~1 MB metadata-cache structure for every file it
    // creates or opens, and by default its free lists hand blocks that large back to the
    // allocator, so each input paid for fresh pages twice (zeroing and page faults inside
    // H5FL_reg_calloc were ~27 % of the time at 137 inputs/s). Unlimited free lists keep it.
    H5set_free_list_limits(-1, -1, -1, -1, -1, -1);
    const char* env = std::getenv("SHEARREV_FUZZ_HDF5_RAW");
    return env != nullptr && std::string(env) == "1";
  }();
  const std::string path = file_path();
  FuzzedDataProvider fdp(data, size);
  shearrev::ReadOptions options;
  if (raw) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    const int mode = fdp.ConsumeIntegralInRange(0, 3);
    options.metadata_only = mode == 1;
    if (mode == 2) options.channels = {"ch" + std::to_string(fdp.ConsumeIntegralInRange(0, 3))};
    const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);  // closes whatever the builder left open
    // Built in memory and written to the file once at close: the same bytes as the default
    // driver, without a system call per metadata write.
    H5Pset_fapl_core(fapl, 1 << 16, /*backing_store=*/true);
    const hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
    if (fdp.ConsumeBool()) {
      H5Pset_attr_creation_order(fcpl, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
    }
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, fapl);
    H5Pclose(fcpl);
    H5Pclose(fapl);
    if (file < 0) return 0;
    FileBuilder(fdp).build(file);
    H5Fclose(file);
  }
  const auto result = shearrev::io::read_hdf5(path, options);
  check_result(result, path);
  return 0;
}
