// HDF5 in shearrev's own layout, "shearrev.dataset.v1" (HDF5 C API, libhdf5 1.10 from Debian).
//
// Layout (the lead copies this block into ARCHITECTURE.md):
//
//   /                                   root group
//     @shearrev_layout  = "shearrev.dataset.v1"   string, required
//     @format_of_origin = "tdms"                  string, required: Dataset::format of what was
//                                                 written ("" when unknown). Informative only:
//                                                 a read Dataset has format "hdf5".
//     @prop:<key>       = "<value>"               string, one per file-level property
//     /blocks                           group, required (may be empty)
//       /blocks/000                     group per block; the name is the block index in decimal,
//                                       zero-padded to >= 3 digits; blocks are read in the
//                                       numeric order of these names
//         @name       = "<block name>"            string, required
//         @prop:<key> = "<value>"                 string, one per block property
//         c000, c001, ...               one dataset per channel, named `c` + index (zero-padded
//                                       to >= 3 digits); read in numeric order
//           1-D, the samples: float64 (little-endian), contiguous, no compression by default;
//           write_hdf5's options may store a channel as float32 or uint8 and chunk it with
//           shuffle + deflate. Readers accept any integer or floating-point type, chunked or
//           compressed storage, and convert to double.
//           @name         = "<channel name>"      string, required (any UTF-8)
//           @unit         = "<unit>"              string, required ("" when none)
//           @t0_s, @dt_s  = <number>              scalar numbers [s], both or neither: the
//                                                 uniform time base; t0_s finite, dt_s finite > 0
//           @time_channel = "<channel name>"      string, optional: explicit time channel; it
//                                                 must name a channel of the same block
//           @prop:<key>   = "<value>"             string, one per channel property
//     any other root-level object       ignored (reserved for additions such as /provenance)
//
// Strings are written as scalar variable-length UTF-8 strings (what h5py writes for `str`);
// readers accept variable- or fixed-length strings, in a scalar or one-element dataspace.
// Attribute creation order is tracked so properties keep their order; files without that
// tracking give their properties in name order. Inside /blocks and the block groups nothing
// else is allowed: an unknown attribute or object is an error, so a typo ("dt" for "dt_s")
// does not silently lose the time base. Every violation is reported as one line
// "<file>: <object path>: <what is wrong>; expected <what the layout says>".
//
// A string value ends at its first NUL byte (C strings in the HDF5 API).
#include <hdf5.h>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/check.hpp"
#include "io/readers.hpp"

namespace shearrev::io {
namespace {
namespace fs = std::filesystem;

constexpr const char* kLayoutAttribute = "shearrev_layout";
constexpr std::string_view kLayoutVersion = "shearrev.dataset.v1";
constexpr const char* kFormatAttribute = "format_of_origin";
constexpr std::string_view kPropertyPrefix = "prop:";
constexpr const char* kBlocksGroup = "blocks";

// --- HDF5 plumbing -------------------------------------------------------------------------

/// HDF5 prints its error stack to stderr by default; the library must never print.
void silence_hdf5() {
  H5open();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

/// Owns one HDF5 identifier and closes it with the matching H5?close.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, -1)), closer_(other.closer_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, -1);
      closer_ = other.closer_;
    }
    return *this;
  }
  ~Handle() { reset(); }

  [[nodiscard]] hid_t get() const { return id_; }
  [[nodiscard]] bool valid() const { return id_ >= 0; }
  /// Closes now and reports whether the close succeeded (H5Fclose flushes).
  bool close() {
    if (id_ < 0) return true;
    const bool ok = closer_(id_) >= 0;
    id_ = -1;
    return ok;
  }

 private:
  void reset() {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = -1;
  }
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

/// The most specific description on the current HDF5 error stack ("file signature not found",
/// "addr overflow" ...), then clears the stack.
std::string hdf5_reason() {
  std::string innermost;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* error, void* data) -> herr_t {
        if (n == 0 && error != nullptr && error->desc != nullptr) {
          *static_cast<std::string*>(data) = error->desc;
        }
        return 0;
      },
      &innermost);
  H5Eclear2(H5E_DEFAULT);
  return innermost.empty() ? std::string("unknown HDF5 error") : innermost;
}

/// `<file>: <object>: <action> failed (<HDF5's reason>)`.
Error hdf5_failure(const std::string& file, const std::string& object, std::string_view action,
                   ErrorCode code = ErrorCode::kCorrupt) {
  return make_error(code, "{}: {}: {} failed ({})", file, object, action, hdf5_reason());
}

std::string type_class_name(H5T_class_t type_class) {
  switch (type_class) {
    case H5T_INTEGER:
      return "integer";
    case H5T_FLOAT:
      return "floating-point";
    case H5T_TIME:
      return "time";
    case H5T_STRING:
      return "string";
    case H5T_BITFIELD:
      return "bitfield";
    case H5T_OPAQUE:
      return "opaque";
    case H5T_COMPOUND:
      return "compound";
    case H5T_REFERENCE:
      return "reference";
    case H5T_ENUM:
      return "enum";
    case H5T_VLEN:
      return "variable-length sequence";
    case H5T_ARRAY:
      return "array";
    default:
      return "unknown";
  }
}

/// Joins an HDF5 object path and a child name.
std::string child_path(const std::string& parent, std::string_view name) {
  return parent == "/" ? "/" + std::string(name) : parent + "/" + std::string(name);
}

/// Decimal index with at least 3 digits, more when `count` needs them.
std::string padded_index(std::size_t index, std::size_t count) {
  std::size_t width = 3;
  for (std::size_t limit = 1000; count > limit && width < 20; limit *= 10) ++width;
  std::string digits = std::to_string(index);
  if (digits.size() < width) digits.insert(0, width - digits.size(), '0');
  return digits;
}

/// Parses the index of a `000`-style (prefix "") or `c000`-style (prefix "c") link name.
std::optional<std::size_t> parse_index(std::string_view name, std::string_view prefix) {
  if (name.size() <= prefix.size() || name.substr(0, prefix.size()) != prefix) return std::nullopt;
  const std::string_view digits = name.substr(prefix.size());
  if (digits.size() > 9) return std::nullopt;
  std::size_t value = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (ec != std::errc() || ptr != digits.data() + digits.size()) return std::nullopt;
  return value;
}

// --- reading -------------------------------------------------------------------------------

struct Link {
  std::string name;
  H5L_type_t type = H5L_TYPE_HARD;
};

class Hdf5Reader {
 public:
  Hdf5Reader(std::string file, const ReadOptions& options)
      : file_(std::move(file)), options_(options) {}

  Expected<Dataset> read();

 private:
  struct ChannelEntry {
    Channel channel;
    Handle dataset;
    std::string object;
  };

  Expected<std::vector<Link>> links_of(hid_t group, const std::string& object);
  Expected<std::vector<std::string>> attribute_names(hid_t object_id, const std::string& object);
  Expected<Handle> open_attribute(hid_t object_id, const std::string& object, const char* name,
                                  std::string_view expected);
  Expected<std::string> read_string(hid_t object_id, const std::string& object, const char* name);
  Expected<double> read_number(hid_t object_id, const std::string& object, const char* name);
  Expected<Handle> open_child(hid_t parent, const std::string& object, const Link& link,
                              H5I_type_t expected, std::string_view expected_text);
  /// Reads `name` (when `name_required`) and every `prop:` attribute; every other attribute must
  /// be in `allowed`, else an error.
  Status read_common_attributes(hid_t object_id, const std::string& object,
                                const std::vector<std::string_view>& allowed,
                                Properties& properties);
  Expected<Block> read_block(hid_t group, const std::string& object);
  Expected<ChannelEntry> read_channel_metadata(Handle dataset, const std::string& object);
  Status check_storage(hid_t dataset, const std::string& object, hid_t file_type,
                       std::size_t count);
  Status decode(ChannelEntry& entry);

  std::string file_;
  const ReadOptions& options_;
  Handle file_id_;
  hsize_t file_size_ = 0;
};

Expected<std::vector<Link>> Hdf5Reader::links_of(hid_t group, const std::string& object) {
  std::vector<Link> links;
  const herr_t status = H5Literate(
      group, H5_INDEX_NAME, H5_ITER_INC, nullptr,
      [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        static_cast<std::vector<Link>*>(data)->push_back(Link{name, info->type});
        return 0;
      },
      &links);
  if (status < 0) return hdf5_failure(file_, object, "listing the group members");
  return links;
}

Expected<std::vector<std::string>> Hdf5Reader::attribute_names(hid_t object_id,
                                                               const std::string& object) {
  const H5A_operator2_t collect = [](hid_t, const char* name, const H5A_info_t*,
                                     void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  std::vector<std::string> names;
  // Creation order keeps property order; it fails when the file does not track it.
  if (H5Aiterate2(object_id, H5_INDEX_CRT_ORDER, H5_ITER_INC, nullptr, collect, &names) >= 0) {
    return names;
  }
  H5Eclear2(H5E_DEFAULT);
  names.clear();
  if (H5Aiterate2(object_id, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names) < 0) {
    return hdf5_failure(file_, object, "listing the attributes");
  }
  return names;
}

Expected<Handle> Hdf5Reader::open_attribute(hid_t object_id, const std::string& object,
                                            const char* name, std::string_view expected) {
  const htri_t exists = H5Aexists(object_id, name);
  if (exists < 0)
    return hdf5_failure(file_, object, fmt::format("looking up attribute '{}'", name));
  if (exists == 0) {
    return make_error(ErrorCode::kCorrupt, "{}: {}: attribute '{}' is missing; expected {}", file_,
                      object, name, expected);
  }
  Handle attribute(H5Aopen(object_id, name, H5P_DEFAULT), H5Aclose);
  if (!attribute.valid()) {
    return hdf5_failure(file_, object, fmt::format("opening attribute '{}'", name));
  }
  return attribute;
}

/// Number of elements of an attribute's dataspace, or an error for a non-simple one.
Expected<hssize_t> element_count(hid_t space, const std::string& file, const std::string& object,
                                 const char* name) {
  const H5S_class_t space_class = H5Sget_simple_extent_type(space);
  if (space_class == H5S_NULL) return hssize_t{0};
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0) return hdf5_failure(file, object, fmt::format("reading the shape of '{}'", name));
  return n;
}

Expected<std::string> Hdf5Reader::read_string(hid_t object_id, const std::string& object,
                                              const char* name) {
  SHEARREV_ASSIGN_OR_RETURN(const Handle attribute,
                            open_attribute(object_id, object, name, "a string"));
  const Handle type(H5Aget_type(attribute.get()), H5Tclose);
  const Handle space(H5Aget_space(attribute.get()), H5Sclose);
  if (!type.valid() || !space.valid()) {
    return hdf5_failure(file_, object, fmt::format("reading the type of attribute '{}'", name));
  }
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_STRING) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: attribute '{}' holds {} values; expected a string", file_, object,
                      name, type_class_name(type_class));
  }
  SHEARREV_ASSIGN_OR_RETURN(const hssize_t n, element_count(space.get(), file_, object, name));
  if (n != 1) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: attribute '{}' holds {} strings; expected exactly one string", file_,
                      object, name, n);
  }
  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) return hdf5_failure(file_, object, fmt::format("reading attribute '{}'", name));
  if (variable > 0) {
    const Handle memory_type(H5Tcopy(H5T_C_S1), H5Tclose);
    if (!memory_type.valid() || H5Tset_size(memory_type.get(), H5T_VARIABLE) < 0 ||
        H5Tset_cset(memory_type.get(), H5Tget_cset(type.get())) < 0) {
      return hdf5_failure(file_, object, fmt::format("reading attribute '{}'", name));
    }
    char* text = nullptr;
    if (H5Aread(attribute.get(), memory_type.get(), &text) < 0) {
      return hdf5_failure(file_, object, fmt::format("reading attribute '{}'", name));
    }
    std::string value = text != nullptr ? std::string(text) : std::string();
    H5free_memory(text);
    return value;
  }
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0 || size > file_size_) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: attribute '{}' claims a {}-byte string in a {}-byte file; expected "
                      "a string that fits the file",
                      file_, object, name, size, file_size_);
  }
  std::string buffer(size, '\0');
  if (H5Aread(attribute.get(), type.get(), buffer.data()) < 0) {
    return hdf5_failure(file_, object, fmt::format("reading attribute '{}'", name));
  }
  if (H5Tget_strpad(type.get()) == H5T_STR_SPACEPAD) {
    const auto end = buffer.find_last_not_of(' ');
    buffer.erase(end == std::string::npos ? 0 : end + 1);
  }
  const auto nul = buffer.find('\0');
  if (nul != std::string::npos) buffer.erase(nul);
  return buffer;
}

Expected<double> Hdf5Reader::read_number(hid_t object_id, const std::string& object,
                                         const char* name) {
  SHEARREV_ASSIGN_OR_RETURN(const Handle attribute,
                            open_attribute(object_id, object, name, "a number"));
  const Handle type(H5Aget_type(attribute.get()), H5Tclose);
  const Handle space(H5Aget_space(attribute.get()), H5Sclose);
  if (!type.valid() || !space.valid()) {
    return hdf5_failure(file_, object, fmt::format("reading the type of attribute '{}'", name));
  }
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_INTEGER && type_class != H5T_FLOAT) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: attribute '{}' holds {} values; expected a number", file_, object,
                      name, type_class_name(type_class));
  }
  SHEARREV_ASSIGN_OR_RETURN(const hssize_t n, element_count(space.get(), file_, object, name));
  if (n != 1) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: attribute '{}' holds {} values; expected exactly one number", file_,
                      object, name, n);
  }
  double value = 0.0;
  if (H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, &value) < 0) {
    return hdf5_failure(file_, object, fmt::format("reading attribute '{}'", name));
  }
  return value;
}

Expected<Handle> Hdf5Reader::open_child(hid_t parent, const std::string& object, const Link& link,
                                        H5I_type_t expected, std::string_view expected_text) {
  const std::string path = child_path(object, link.name);
  if (link.type != H5L_TYPE_HARD) {
    return make_error(ErrorCode::kCorrupt, "{}: {}: is a {} link; expected {}", file_, path,
                      link.type == H5L_TYPE_SOFT ? "soft" : "external", expected_text);
  }
  Handle child(H5Oopen(parent, link.name.c_str(), H5P_DEFAULT), H5Oclose);
  if (!child.valid()) return hdf5_failure(file_, path, "opening the object");
  const H5I_type_t type = H5Iget_type(child.get());
  if (type != expected) {
    const char* found = type == H5I_GROUP      ? "a group"
                        : type == H5I_DATASET  ? "a dataset"
                        : type == H5I_DATATYPE ? "a named datatype"
                                               : "an unknown object";
    return make_error(ErrorCode::kCorrupt, "{}: {}: is {}; expected {}", file_, path, found,
                      expected_text);
  }
  return child;
}

Status Hdf5Reader::read_common_attributes(hid_t object_id, const std::string& object,
                                          const std::vector<std::string_view>& allowed,
                                          Properties& properties) {
  SHEARREV_ASSIGN_OR_RETURN(const auto names, attribute_names(object_id, object));
  for (const std::string& name : names) {
    if (std::string_view(name).substr(0, kPropertyPrefix.size()) == kPropertyPrefix) {
      SHEARREV_ASSIGN_OR_RETURN(std::string value, read_string(object_id, object, name.c_str()));
      properties.set(name.substr(kPropertyPrefix.size()), std::move(value));
      continue;
    }
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += std::string(a) + ", ";
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: attribute '{}' is not part of {}; expected only {}prop:<key>",
                        file_, object, name, kLayoutVersion, list);
    }
  }
  return Status::ok();
}

Status Hdf5Reader::check_storage(hid_t dataset, const std::string& object, hid_t file_type,
                                 std::size_t count) {
  const std::size_t type_size = H5Tget_size(file_type);
  if (type_size == 0) return hdf5_failure(file_, object, "reading the element size");
  if (count == 0) return Status::ok();
  if (count > std::numeric_limits<std::size_t>::max() / 8 / type_size) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: dataset claims {} values; expected a size that "
                      "fits in memory",
                      file_, object, count);
  }
  const std::size_t needed = count * type_size;
  const Handle dcpl(H5Dget_create_plist(dataset), H5Pclose);
  if (!dcpl.valid()) return hdf5_failure(file_, object, "reading the storage layout");
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  const hsize_t stored = H5Dget_storage_size(dataset);
  if (stored == 0) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: dataset claims {} values but stores no data; expected the samples "
                      "to be written",
                      file_, object, count);
  }
  switch (layout) {
    case H5D_CONTIGUOUS: {
      const haddr_t offset = H5Dget_offset(dataset);
      if (stored != needed || offset == HADDR_UNDEF || offset > file_size_ ||
          needed > file_size_ - offset) {
        return make_error(
            ErrorCode::kCorrupt,
            "{}: {}: dataset claims {} values ({} bytes) stored at byte offset {}, "
            "but the file has {} bytes; expected the data to fit the file",
            file_, object, count, needed,
            offset == HADDR_UNDEF ? std::string("(undefined)") : std::to_string(offset),
            file_size_);
      }
      return Status::ok();
    }
    case H5D_COMPACT:
      if (stored != needed) {
        return make_error(ErrorCode::kCorrupt,
                          "{}: {}: compact dataset claims {} values ({} bytes) but stores {} "
                          "bytes; expected them to match",
                          file_, object, count, needed, stored);
      }
      return Status::ok();
    case H5D_CHUNKED: {
      // deflate's best ratio is about 1032:1; a larger claim is a corrupt extent (and would
      // make us allocate memory the file cannot fill).
      constexpr hsize_t kMaxRatio = 1100;
      if (needed / kMaxRatio > stored + 1024 * 1024) {
        return make_error(ErrorCode::kCorrupt,
                          "{}: {}: chunked dataset claims {} values ({} bytes) from {} stored "
                          "bytes; expected at most {}:1 compression",
                          file_, object, count, needed, stored, kMaxRatio);
      }
      return Status::ok();
    }
    default:
      return make_error(ErrorCode::kUnsupported,
                        "{}: {}: dataset uses a virtual or unknown storage layout; expected "
                        "contiguous, compact or chunked storage",
                        file_, object);
  }
}

Expected<Hdf5Reader::ChannelEntry> Hdf5Reader::read_channel_metadata(Handle dataset,
                                                                     const std::string& object) {
  ChannelEntry entry;
  entry.object = object;
  Channel& channel = entry.channel;
  const hid_t id = dataset.get();
  SHEARREV_ASSIGN_OR_RETURN(channel.name, read_string(id, object, "name"));
  SHEARREV_ASSIGN_OR_RETURN(channel.unit, read_string(id, object, "unit"));
  SHEARREV_RETURN_IF_ERROR(read_common_attributes(
      id, object, {"name", "unit", "t0_s", "dt_s", "time_channel"}, channel.properties));
  const htri_t has_t0 = H5Aexists(id, "t0_s");
  const htri_t has_dt = H5Aexists(id, "dt_s");
  const htri_t has_time_channel = H5Aexists(id, "time_channel");
  if (has_t0 < 0 || has_dt < 0 || has_time_channel < 0) {
    return hdf5_failure(file_, object, "looking up the time-base attributes");
  }
  if ((has_t0 > 0) != (has_dt > 0)) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: attribute '{}' is missing; expected both t0_s and dt_s or neither",
                      file_, object, has_t0 > 0 ? "dt_s" : "t0_s");
  }
  if (has_t0 > 0) {
    SHEARREV_ASSIGN_OR_RETURN(const double t0, read_number(id, object, "t0_s"));
    SHEARREV_ASSIGN_OR_RETURN(const double dt, read_number(id, object, "dt_s"));
    if (!std::isfinite(t0)) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: attribute 't0_s' is {}; expected a finite time [s]", file_, object,
                        t0);
    }
    if (!std::isfinite(dt) || !(dt > 0.0)) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: attribute 'dt_s' is {}; expected a finite sampling interval > 0 s",
                        file_, object, dt);
    }
    channel.time_base = TimeBase{.t0_s = t0, .dt_s = dt};
  }
  if (has_time_channel > 0) {
    SHEARREV_ASSIGN_OR_RETURN(channel.time_channel, read_string(id, object, "time_channel"));
  }

  const Handle space(H5Dget_space(id), H5Sclose);
  const Handle type(H5Dget_type(id), H5Tclose);
  if (!space.valid() || !type.valid()) return hdf5_failure(file_, object, "reading the shape");
  const H5S_class_t space_class = H5Sget_simple_extent_type(space.get());
  const int rank = space_class == H5S_SIMPLE ? H5Sget_simple_extent_ndims(space.get()) : 0;
  if (rank < 0) return hdf5_failure(file_, object, "reading the shape");
  if (space_class != H5S_SIMPLE || rank != 1) {
    std::string shape = space_class == H5S_NULL ? "a null dataspace" : "a scalar";
    if (space_class == H5S_SIMPLE) {
      std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
      H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
      shape = fmt::format("{} dimensions ({})", rank, fmt::join(dims, " x "));
    }
    return make_error(ErrorCode::kCorrupt, "{}: {}: dataset has {}; expected a 1-D dataset", file_,
                      object, shape);
  }
  hsize_t length = 0;
  H5Sget_simple_extent_dims(space.get(), &length, nullptr);
  const H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_INTEGER && type_class != H5T_FLOAT) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: {}: dataset holds {} values; expected integer or floating-point numbers",
                      file_, object, type_class_name(type_class));
  }
  if (length > std::numeric_limits<std::size_t>::max()) {
    return make_error(ErrorCode::kCorrupt, "{}: {}: dataset claims {} values; expected fewer",
                      file_, object, length);
  }
  channel.count = static_cast<std::size_t>(length);
  SHEARREV_RETURN_IF_ERROR(check_storage(id, object, type.get(), channel.count));
  entry.dataset = std::move(dataset);
  return entry;
}

/// Sizes `samples` to `count` zeros. For large channels on Linux the buffer is first marked for
/// transparent huge pages: on the virtual machines we run on, 4 KiB page faults dominate reading
/// 10^7 samples (measured 1.0 s of CPU for 2 x 10^7 samples without, 0.1 s with).
void allocate_samples(std::vector<double>& samples, std::size_t count) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::size_t kHugePageWorthwhile = std::size_t{8} << 20;  // bytes
  if (count * sizeof(double) >= kHugePageWorthwhile && samples.capacity() < count) {
    samples.clear();
    samples.shrink_to_fit();
    samples.reserve(count);
    constexpr std::uintptr_t kPage = 4096;
    const auto begin = reinterpret_cast<std::uintptr_t>(samples.data());
    const std::uintptr_t first = (begin + kPage - 1) & ~(kPage - 1);
    const std::uintptr_t last = (begin + count * sizeof(double)) & ~(kPage - 1);
    // Advisory only: when the kernel says no, the read is just slower.
    if (last > first) {
      (void)::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
    }
  }
#endif
  samples.resize(count);
}

Status Hdf5Reader::decode(ChannelEntry& entry) {
  Channel& channel = entry.channel;
  allocate_samples(channel.samples, channel.count);
  if (channel.count > 0 && H5Dread(entry.dataset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL,
                                   H5P_DEFAULT, channel.samples.data()) < 0) {
    channel.samples.clear();
    return hdf5_failure(file_, entry.object, "reading the samples");
  }
  channel.decoded = true;
  return Status::ok();
}

Expected<Block> Hdf5Reader::read_block(hid_t group, const std::string& object) {
  Block block;
  SHEARREV_ASSIGN_OR_RETURN(block.name, read_string(group, object, "name"));
  SHEARREV_RETURN_IF_ERROR(read_common_attributes(group, object, {"name"}, block.properties));

  SHEARREV_ASSIGN_OR_RETURN(const auto links, links_of(group, object));
  std::vector<std::pair<std::size_t, const Link*>> ordered;
  for (const Link& link : links) {
    const auto index = parse_index(link.name, "c");
    if (!index) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: unexpected object '{}'; expected only channel datasets named "
                        "c000, c001, ...",
                        file_, object, link.name);
    }
    ordered.emplace_back(*index, &link);
  }
  std::sort(ordered.begin(), ordered.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<ChannelEntry> entries;
  entries.reserve(ordered.size());
  for (std::size_t k = 0; k < ordered.size(); ++k) {
    const Link& link = *ordered[k].second;
    if (k > 0 && ordered[k].first == ordered[k - 1].first) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: '{}' and '{}' have the same index; expected "
                        "one dataset per channel index",
                        file_, object, ordered[k - 1].second->name, link.name);
    }
    SHEARREV_ASSIGN_OR_RETURN(Handle dataset,
                              open_child(group, object, link, H5I_DATASET, "a channel dataset"));
    SHEARREV_ASSIGN_OR_RETURN(
        ChannelEntry entry,
        read_channel_metadata(std::move(dataset), child_path(object, link.name)));
    entries.push_back(std::move(entry));
  }

  for (auto& entry : entries) block.channels.push_back(entry.channel);
  // Decide what to decode: requested channels, plus the explicit time channels they use.
  std::vector<bool> decode_it(entries.size(), false);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const Channel& channel = entries[k].channel;
    const Channel* time_channel = nullptr;
    if (!channel.time_channel.empty()) {
      time_channel = block.find_channel(channel.time_channel);
      if (time_channel == nullptr) {
        return make_error(ErrorCode::kCorrupt,
                          "{}: {}: attribute 'time_channel' is '{}'; expected the name of a "
                          "channel in this block: {}",
                          file_, entries[k].object, channel.time_channel, block.channel_list());
      }
    }
    if (options_.wants(channel.name)) {
      decode_it[k] = true;
      if (time_channel != nullptr) {
        decode_it[static_cast<std::size_t>(time_channel - block.channels.data())] = true;
      }
    }
  }
  block.channels.clear();
  for (std::size_t k = 0; k < entries.size(); ++k) {
    if (decode_it[k]) SHEARREV_RETURN_IF_ERROR(decode(entries[k]));
    block.channels.push_back(std::move(entries[k].channel));
  }
  return block;
}

Expected<Dataset> Hdf5Reader::read() {
  std::error_code ec;
  if (!fs::exists(file_, ec)) return make_error(ErrorCode::kNotFound, "{}: no such file", file_);
  if (fs::is_directory(file_, ec)) {
    return make_error(ErrorCode::kIo, "{}: is a directory, expected an HDF5 file", file_);
  }
  {
    const Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    // Inputs are never modified and may sit on read-only media: no file locks.
    if (!fapl.valid() || H5Pset_file_locking(fapl.get(), false, true) < 0) {
      return hdf5_failure(file_, "/", "creating file-access properties", ErrorCode::kIo);
    }
    file_id_ = Handle(H5Fopen(file_.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
    // Read the reason before any other HDF5 call (closing fapl) clears the error stack.
    if (!file_id_.valid()) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: cannot open as HDF5 ({}); expected an HDF5 "
                        "file in the {} layout",
                        file_, hdf5_reason(), kLayoutVersion);
    }
  }
  if (H5Fget_filesize(file_id_.get(), &file_size_) < 0) {
    return hdf5_failure(file_, "/", "reading the file size");
  }
  const Handle root(H5Gopen2(file_id_.get(), "/", H5P_DEFAULT), H5Gclose);
  if (!root.valid()) return hdf5_failure(file_, "/", "opening the root group");

  const htri_t has_layout = H5Aexists(root.get(), kLayoutAttribute);
  if (has_layout < 0) return hdf5_failure(file_, "/", "looking up the layout attribute");
  if (has_layout == 0) {
    return make_error(ErrorCode::kUnsupported,
                      "{}: /: attribute '{}' is missing; expected a file written by shearrev in "
                      "the {} layout (other HDF5 layouts are not read)",
                      file_, kLayoutAttribute, kLayoutVersion);
  }
  SHEARREV_ASSIGN_OR_RETURN(const std::string layout,
                            read_string(root.get(), "/", kLayoutAttribute));
  if (layout != kLayoutVersion) {
    return make_error(ErrorCode::kUnsupported, "{}: /: attribute '{}' is '{}'; expected '{}'",
                      file_, kLayoutAttribute, layout, kLayoutVersion);
  }
  Dataset dataset;
  dataset.format = "hdf5";
  dataset.path = file_;
  SHEARREV_ASSIGN_OR_RETURN(const std::string origin,
                            read_string(root.get(), "/", kFormatAttribute));
  (void)origin;  // informative only (see the layout above)
  SHEARREV_RETURN_IF_ERROR(read_common_attributes(
      root.get(), "/", {kLayoutAttribute, kFormatAttribute}, dataset.properties));

  const std::string blocks_object = "/blocks";
  const htri_t has_blocks = H5Lexists(root.get(), kBlocksGroup, H5P_DEFAULT);
  if (has_blocks < 0) return hdf5_failure(file_, blocks_object, "looking up the group");
  if (has_blocks == 0) {
    return make_error(ErrorCode::kCorrupt, "{}: {}: group is missing; expected one group per block",
                      file_, blocks_object);
  }
  SHEARREV_ASSIGN_OR_RETURN(const auto root_links, links_of(root.get(), "/"));
  const auto blocks_link = std::find_if(root_links.begin(), root_links.end(),
                                        [](const Link& l) { return l.name == kBlocksGroup; });
  SHEARREV_CHECK(blocks_link != root_links.end(), "H5Lexists and H5Literate disagree on /blocks");
  SHEARREV_ASSIGN_OR_RETURN(const Handle blocks, open_child(root.get(), "/", *blocks_link,
                                                            H5I_GROUP, "a group of blocks"));
  SHEARREV_ASSIGN_OR_RETURN(const auto block_links, links_of(blocks.get(), blocks_object));
  std::vector<std::pair<std::size_t, const Link*>> ordered;
  for (const Link& link : block_links) {
    const auto index = parse_index(link.name, "");
    if (!index) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: unexpected object '{}'; expected only block groups named 000, "
                        "001, ...",
                        file_, blocks_object, link.name);
    }
    ordered.emplace_back(*index, &link);
  }
  std::sort(ordered.begin(), ordered.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t k = 0; k < ordered.size(); ++k) {
    const Link& link = *ordered[k].second;
    if (k > 0 && ordered[k].first == ordered[k - 1].first) {
      return make_error(ErrorCode::kCorrupt,
                        "{}: {}: '{}' and '{}' have the same index; expected "
                        "one group per block index",
                        file_, blocks_object, ordered[k - 1].second->name, link.name);
    }
    SHEARREV_ASSIGN_OR_RETURN(const Handle group, open_child(blocks.get(), blocks_object, link,
                                                             H5I_GROUP, "a block group"));
    SHEARREV_ASSIGN_OR_RETURN(Block block,
                              read_block(group.get(), child_path(blocks_object, link.name)));
    dataset.blocks.push_back(std::move(block));
  }
  return dataset;
}

// --- writing -------------------------------------------------------------------------------

/// Everything write_hdf5 refuses, checked before any file is touched.
/// The bytes given for a uint8 channel (Hdf5WriteOptions::uint8_samples), or nullptr.
const std::span<const std::uint8_t>* byte_samples(const Hdf5WriteOptions& options,
                                                  const std::string& name) {
  for (const auto& [channel, bytes] : options.uint8_samples) {
    if (channel == name) return &bytes;
  }
  return nullptr;
}

Status validate_for_writing(const Dataset& dataset, const std::string& file) {
  for (const Block& block : dataset.blocks) {
    for (const Channel& channel : block.channels) {
      if (!channel.decoded && channel.count > 0) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: block '{}': channel '{}' has {} samples that were not decoded; "
                          "expected every channel to be read in full before writing",
                          file, block.name, channel.name, channel.count);
      }
      if (channel.time_base) {
        const TimeBase& tb = *channel.time_base;
        if (!std::isfinite(tb.t0_s) || !std::isfinite(tb.dt_s) || !(tb.dt_s > 0.0)) {
          return make_error(ErrorCode::kInvalidArgument,
                            "{}: block '{}': channel '{}' has time base t0 = {} s, dt = {} s; "
                            "expected finite values with dt > 0",
                            file, block.name, channel.name, tb.t0_s, tb.dt_s);
        }
      }
      if (!channel.time_channel.empty() && block.find_channel(channel.time_channel) == nullptr) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: block '{}': channel '{}' names time channel '{}', which is not in "
                          "the block; the channels are: {}",
                          file, block.name, channel.name, channel.time_channel,
                          block.channel_list());
      }
    }
  }
  return Status::ok();
}

class Hdf5Writer {
 public:
  Hdf5Writer(std::string file, Hdf5WriteOptions options)
      : file_(std::move(file)), options_(std::move(options)) {}
  Status write(const Dataset& dataset, const fs::path& temporary);

 private:
  Status init_types();
  Status write_string(hid_t object_id, const std::string& object, const std::string& name,
                      const std::string& value);
  Status write_number(hid_t object_id, const std::string& object, const char* name, double value);
  Status write_properties(hid_t object_id, const std::string& object, const Properties& properties);
  Handle object_create_plist(hid_t plist_class);
  Status write_channel(hid_t block_group, const std::string& block_object, const Channel& channel,
                       const std::string& link_name);

  std::string file_;
  Hdf5WriteOptions options_;
  Handle string_type_;
  Handle scalar_space_;
  Handle attribute_cpl_;
};

Status Hdf5Writer::init_types() {
  string_type_ = Handle(H5Tcopy(H5T_C_S1), H5Tclose);
  scalar_space_ = Handle(H5Screate(H5S_SCALAR), H5Sclose);
  attribute_cpl_ = Handle(H5Pcreate(H5P_ATTRIBUTE_CREATE), H5Pclose);
  if (!string_type_.valid() || !scalar_space_.valid() || !attribute_cpl_.valid() ||
      H5Tset_size(string_type_.get(), H5T_VARIABLE) < 0 ||
      H5Tset_cset(string_type_.get(), H5T_CSET_UTF8) < 0 ||
      H5Pset_char_encoding(attribute_cpl_.get(), H5T_CSET_UTF8) < 0) {
    return hdf5_failure(file_, "/", "creating the string type", ErrorCode::kIo);
  }
  return Status::ok();
}

Status Hdf5Writer::write_string(hid_t object_id, const std::string& object, const std::string& name,
                                const std::string& value) {
  const Handle attribute(H5Acreate2(object_id, name.c_str(), string_type_.get(),
                                    scalar_space_.get(), attribute_cpl_.get(), H5P_DEFAULT),
                         H5Aclose);
  const char* text = value.c_str();
  if (!attribute.valid() || H5Awrite(attribute.get(), string_type_.get(), &text) < 0) {
    return hdf5_failure(file_, object, fmt::format("writing attribute '{}'", name), ErrorCode::kIo);
  }
  return Status::ok();
}

Status Hdf5Writer::write_number(hid_t object_id, const std::string& object, const char* name,
                                double value) {
  const Handle attribute(H5Acreate2(object_id, name, H5T_IEEE_F64LE, scalar_space_.get(),
                                    attribute_cpl_.get(), H5P_DEFAULT),
                         H5Aclose);
  if (!attribute.valid() || H5Awrite(attribute.get(), H5T_NATIVE_DOUBLE, &value) < 0) {
    return hdf5_failure(file_, object, fmt::format("writing attribute '{}'", name), ErrorCode::kIo);
  }
  return Status::ok();
}

Status Hdf5Writer::write_properties(hid_t object_id, const std::string& object,
                                    const Properties& properties) {
  for (const auto& [key, value] : properties.entries()) {
    SHEARREV_RETURN_IF_ERROR(
        write_string(object_id, object, std::string(kPropertyPrefix) + key, value));
  }
  return Status::ok();
}

/// A creation property list that tracks attribute creation order (so properties keep order).
Handle Hdf5Writer::object_create_plist(hid_t plist_class) {
  Handle plist(H5Pcreate(plist_class), H5Pclose);
  if (plist.valid() &&
      H5Pset_attr_creation_order(plist.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED) < 0) {
    return Handle();
  }
  return plist;
}

Status Hdf5Writer::write_channel(hid_t block_group, const std::string& block_object,
                                 const Channel& channel, const std::string& link_name) {
  const std::string object = child_path(block_object, link_name);
  const std::span<const std::uint8_t>* bytes = byte_samples(options_, channel.name);
  const hsize_t length = bytes != nullptr ? bytes->size() : channel.samples.size();
  const Handle space(H5Screate_simple(1, &length, nullptr), H5Sclose);
  Handle dcpl = object_create_plist(H5P_DATASET_CREATE);
  const auto listed = [&channel](const std::vector<std::string>& names) {
    return std::find(names.begin(), names.end(), channel.name) != names.end();
  };
  const hid_t file_type = listed(options_.uint8_channels)     ? H5T_STD_U8LE
                          : listed(options_.float32_channels) ? H5T_IEEE_F32LE
                                                              : H5T_IEEE_F64LE;
  bool prepared =
      space.valid() && dcpl.valid() && H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER) >= 0;
  if (prepared && options_.deflate_level > 0 && length > 0) {
    // Chunks of 2^16 samples (0.5 MB as float64): large enough for the filters to work, small
    // enough that reading part of a channel stays cheap.
    const hsize_t chunk = std::min<hsize_t>(length, 65536);
    prepared = H5Pset_chunk(dcpl.get(), 1, &chunk) >= 0 && H5Pset_shuffle(dcpl.get()) >= 0 &&
               H5Pset_deflate(dcpl.get(), static_cast<unsigned>(options_.deflate_level)) >= 0;
  } else if (prepared) {
    // Contiguous, uncompressed and never pre-filled: the fastest write for 10^7 samples.
    prepared = H5Pset_layout(dcpl.get(), H5D_CONTIGUOUS) >= 0;
  }
  if (!prepared) return hdf5_failure(file_, object, "preparing the dataset", ErrorCode::kIo);
  const Handle dataset(H5Dcreate2(block_group, link_name.c_str(), file_type, space.get(),
                                  H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                       H5Dclose);
  if (!dataset.valid()) return hdf5_failure(file_, object, "creating the dataset", ErrorCode::kIo);
  const hid_t memory_type = bytes != nullptr ? H5T_NATIVE_UINT8 : H5T_NATIVE_DOUBLE;
  const void* data = bytes != nullptr ? static_cast<const void*>(bytes->data())
                                      : static_cast<const void*>(channel.samples.data());
  if (length > 0 && H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    return hdf5_failure(file_, object, "writing the samples", ErrorCode::kIo);
  }
  SHEARREV_RETURN_IF_ERROR(write_string(dataset.get(), object, "name", channel.name));
  SHEARREV_RETURN_IF_ERROR(write_string(dataset.get(), object, "unit", channel.unit));
  if (channel.time_base) {
    SHEARREV_RETURN_IF_ERROR(write_number(dataset.get(), object, "t0_s", channel.time_base->t0_s));
    SHEARREV_RETURN_IF_ERROR(write_number(dataset.get(), object, "dt_s", channel.time_base->dt_s));
  }
  if (!channel.time_channel.empty()) {
    SHEARREV_RETURN_IF_ERROR(
        write_string(dataset.get(), object, "time_channel", channel.time_channel));
  }
  return write_properties(dataset.get(), object, channel.properties);
}

Status Hdf5Writer::write(const Dataset& dataset, const fs::path& temporary) {
  SHEARREV_RETURN_IF_ERROR(init_types());
  Handle fcpl = object_create_plist(H5P_FILE_CREATE);
  Handle gcpl = object_create_plist(H5P_GROUP_CREATE);
  if (!fcpl.valid() || !gcpl.valid()) {
    return hdf5_failure(file_, "/", "creating file properties", ErrorCode::kIo);
  }
  Handle file(H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT), H5Fclose);
  if (!file.valid()) {
    return make_error(ErrorCode::kIo, "{}: cannot create output ({})", file_, hdf5_reason());
  }
  {
    const Handle root(H5Gopen2(file.get(), "/", H5P_DEFAULT), H5Gclose);
    if (!root.valid()) return hdf5_failure(file_, "/", "opening the root group", ErrorCode::kIo);
    SHEARREV_RETURN_IF_ERROR(
        write_string(root.get(), "/", kLayoutAttribute, std::string(kLayoutVersion)));
    SHEARREV_RETURN_IF_ERROR(write_string(root.get(), "/", kFormatAttribute, dataset.format));
    SHEARREV_RETURN_IF_ERROR(write_properties(root.get(), "/", dataset.properties));
    const Handle blocks(H5Gcreate2(root.get(), kBlocksGroup, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                        H5Gclose);
    if (!blocks.valid())
      return hdf5_failure(file_, "/blocks", "creating the group", ErrorCode::kIo);
    for (std::size_t b = 0; b < dataset.blocks.size(); ++b) {
      const Block& block = dataset.blocks[b];
      const std::string name = padded_index(b, dataset.blocks.size());
      const std::string object = "/blocks/" + name;
      const Handle group(
          H5Gcreate2(blocks.get(), name.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose);
      if (!group.valid()) return hdf5_failure(file_, object, "creating the group", ErrorCode::kIo);
      SHEARREV_RETURN_IF_ERROR(write_string(group.get(), object, "name", block.name));
      SHEARREV_RETURN_IF_ERROR(write_properties(group.get(), object, block.properties));
      for (std::size_t c = 0; c < block.channels.size(); ++c) {
        SHEARREV_RETURN_IF_ERROR(write_channel(group.get(), object, block.channels[c],
                                               "c" + padded_index(c, block.channels.size())));
      }
    }
  }
  if (!file.close()) return hdf5_failure(file_, "/", "closing (flushing) the file", ErrorCode::kIo);
  return Status::ok();
}

/// Names and values in a message come from the file and may hold line breaks or other control
/// characters; escape them (`\xNN`) so the message stays one printable line. Found by fuzz_hdf5.
Error one_line(const Error& error) {
  std::string text;
  text.reserve(error.message.size());
  for (const char c : error.message) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) {
      text += fmt::format("\\x{:02x}", byte);
    } else {
      text += c;
    }
  }
  return Error{error.code, std::move(text)};
}

}  // namespace

Expected<Dataset> read_hdf5(const fs::path& path, const ReadOptions& options) {
  silence_hdf5();
  Hdf5Reader reader(path.string(), options);
  auto dataset = reader.read();
  if (!dataset) return one_line(dataset.error());
  return dataset;
}

Status write_hdf5(const Dataset& dataset, const fs::path& path, const Hdf5WriteOptions& options) {
  silence_hdf5();
  const std::string file = path.string();
  const Status valid = validate_for_writing(dataset, file);
  if (!valid) return one_line(valid.error());
  if (options.deflate_level < 0 || options.deflate_level > 9) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: HDF5 deflate level {}; expected 0 (none) to 9", file,
                      options.deflate_level);
  }
  for (const auto& [name, bytes] : options.uint8_samples) {
    if (std::find(options.uint8_channels.begin(), options.uint8_channels.end(), name) ==
        options.uint8_channels.end()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: channel '{}' is given as bytes but is not in uint8_channels", file,
                        name);
    }
  }
  for (const Block& block : dataset.blocks) {
    for (const Channel& channel : block.channels) {
      if (std::find(options.uint8_channels.begin(), options.uint8_channels.end(), channel.name) ==
          options.uint8_channels.end()) {
        continue;
      }
      if (const auto* bytes = byte_samples(options, channel.name); bytes != nullptr) {
        if (!channel.samples.empty() || channel.count != bytes->size()) {
          return make_error(ErrorCode::kInvalidArgument,
                            "{}: channel '{}' is given as {} bytes but holds {} samples of {}; "
                            "expected no samples and a count equal to the bytes",
                            file, channel.name, bytes->size(), channel.samples.size(),
                            channel.count);
        }
        continue;  // bytes are always whole numbers 0..255
      }
      for (std::size_t i = 0; i < channel.samples.size(); ++i) {
        const double v = channel.samples[i];
        if (!(v >= 0.0 && v <= 255.0 && v == std::floor(v))) {
          return make_error(ErrorCode::kInvalidArgument,
                            "{}: channel '{}' sample {} is {}; expected a whole number 0..255 to "
                            "store it as uint8",
                            file, channel.name, i, v);
        }
      }
    }
  }
  const Status written = write_via_temporary(path, [&](const fs::path& temporary) -> Status {
    Hdf5Writer writer(file, options);
    return writer.write(dataset, temporary);
  });
  if (!written) return one_line(written.error());
  return Status::ok();
}

}  // namespace shearrev::io
