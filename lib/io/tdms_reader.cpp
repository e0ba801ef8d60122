// NI TDMS reader: parse_tdms / read_tdms (declared in io/readers.hpp).
//
// Hand-written because Debian ships no TDMS library. The layout follows NI's "TDMS File Format
// Internal Structure"; DAQmx raw data, NI_Scale metadata and truncated final chunks follow
// adamreeve/npTDMS (see tdms_format.hpp). What becomes of each TDMS object:
//
//   file object "/"              -> Dataset::properties
//   group "/'g'"                 -> Block named g, Block::properties
//   channel "/'g'/'c'"           -> Channel c of block g; unit from `unit_string`; uniform time
//                                   base from `wf_increment` [s] and `wf_start_offset` [s]
//                                   (default 0) when wf_increment > 0; `wf_start_time` stays an
//                                   ISO 8601 property. Property `tdms_data_type` names the raw
//                                   type ("f64", "i16", "daqmx i16", "string" ...). Property
//                                   `shearrev_time_channel` (written by write_tdms) naming a
//                                   channel of the same group becomes `time_channel`.
//
// Property values become strings: integers in decimal, floats in their shortest round-trip
// form, booleans "true"/"false", timestamps ISO 8601 UTC with microseconds, complex "re+imi".
//
// Channel data becomes double:
//   * integers, floats and booleans (0/1) by value (64-bit integers beyond 2^53 round);
//   * timestamps as seconds relative to the channel's first sample, whose absolute time is kept
//     in the property `tdms_timestamp_origin` (ISO 8601); the unit is "s" unless unit_string
//     says otherwise;
//   * strings are not samples: the channel keeps its name, properties and count, decoded=false;
//   * complex values cannot be decoded (kUnsupported when such a channel is requested; exclude
//     it through ReadOptions::channels); extended floats and fixed point cannot even be skipped
//     because their size is not fixed by the format, so any file holding them is kUnsupported;
//   * DAQmx raw data: the raw integers of the channel's scaler, then its NI_Scale chain.
// Scaling: when NI_Scaling_Status is "unscaled" (or, for DAQmx raw data, absent), the scale
// chain of the channel (else of its group, else of the file) is applied as npTDMS does: the last
// scale NI_Scale[N-1] is the output, each scale's NI_Scale[k]_<Type>_Input_Source names the
// scale it takes as input (absent or 0xFFFFFFFF = the raw data), and a scale index without a
// Scale_Type is the DAQmx scaler with that scale id. Linear and Polynomial are supported; any
// other type is kUnsupported naming it. A scaled channel's NI_Scaling_Status becomes "scaled".
//
// Segment sizes: a lead-in whose next-segment offset or raw-data offset points past the end
// of the file is an error (the file is truncated or corrupt). The one exception is the
// next-segment offset 0xFFFFFFFFFFFFFFFF that LabVIEW leaves when it crashes mid-segment: that
// segment runs to the end of the file. Raw data that is not a whole number of chunks is read as
// npTDMS does: the values of the last, shorter chunk are shared out in proportion (contiguous
// and interleaved), in order (contiguous data of a crash-truncated segment), or buffer by
// buffer (DAQmx).
//
// The reader makes two passes over the bytes: the first reads all metadata and counts values
// (every length and offset is checked against the file size here), the second allocates each
// requested channel once and decodes into it. Nothing is allocated from a count before that
// count has been checked against the bytes that must hold it.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/check.hpp"
#include "io/mapped_file.hpp"
#include "io/readers.hpp"
#include "io/tdms_format.hpp"

namespace shearrev::io {
namespace {
using namespace tdms_detail;  // NOLINT(google-build-using-namespace): internal constants

constexpr std::size_t kNpos = static_cast<std::size_t>(-1);
/// Distinct properties one object may carry. Properties::set is linear in the number of
/// entries, so an unbounded count would make a crafted file quadratic.
constexpr std::size_t kMaxPropertiesPerObject = 4096;
/// Longest NI_Scale chain we follow (real DAQmx channels use two or three).
constexpr std::size_t kMaxScales = 1024;

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           auto lower = [](char c) { return (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c; };
           return lower(x) == lower(y);
         });
}

std::optional<double> parse_double(std::string_view s) {
  double out = 0.0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return out;
}

std::optional<std::int64_t> parse_integer(std::string_view s) {
  std::int64_t out = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (ec == std::errc() && ptr == s.data() + s.size()) return out;
  // Integers written as floating point ("2.0").
  auto d = parse_double(s);
  if (d && std::isfinite(*d) && *d == std::floor(*d) && std::fabs(*d) < 9.0e15) {
    return static_cast<std::int64_t>(*d);
  }
  return std::nullopt;
}

bool checked_add(std::uint64_t& acc, std::uint64_t v) {
  return !__builtin_add_overflow(acc, v, &acc);
}

/// Sizes `v` to `n` zeros. Large buffers are advised to use transparent huge pages first (as
/// numpy does for arrays of 4 MB and more): the first touch of 160 MB of fresh memory then
/// costs a few hundred page faults instead of forty thousand, which dominates reading a big
/// file once the decode itself is a memcpy. The advice is only a hint; failure is harmless.
void allocate_samples(std::vector<double>& v, std::size_t n) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{1} << 21;
  v.reserve(n);
  const std::size_t bytes = n * sizeof(double);
  if (bytes >= (std::size_t{4} << 20)) {
    const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t lo = (begin + kHuge - 1) & ~(kHuge - 1);
    const std::uintptr_t hi = (begin + bytes) & ~(kHuge - 1);
    if (hi > lo) (void)::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  }
  v.resize(n);
}

/// Insertion-ordered properties with O(1) lookup; copied into core Properties at the end.
class PropertyBag {
 public:
  /// false when the object already has kMaxPropertiesPerObject other properties.
  bool set(std::string key, std::string value) {
    auto it = index_.find(key);
    if (it != index_.end()) {
      entries_[it->second].second = std::move(value);
      return true;
    }
    if (entries_.size() >= kMaxPropertiesPerObject) return false;
    index_.emplace(key, entries_.size());
    entries_.emplace_back(std::move(key), std::move(value));
    return true;
  }
  [[nodiscard]] const std::string* get(const std::string& key) const {
    auto it = index_.find(key);
    return it == index_.end() ? nullptr : &entries_[it->second].second;
  }
  [[nodiscard]] const std::vector<std::pair<std::string, std::string>>& entries() const {
    return entries_;
  }
  void copy_to(Properties& out) const {
    for (const auto& [k, v] : entries_) out.set(k, v);
  }

 private:
  std::vector<std::pair<std::string, std::string>> entries_;
  std::unordered_map<std::string, std::size_t> index_;
};

struct DaqmxScaler {
  std::uint32_t type = 0;         ///< tdsDataType equivalent of the scaler's type code
  std::uint32_t buffer = 0;       ///< raw buffer index
  std::uint32_t byte_offset = 0;  ///< offset of the value within one row of that buffer
  int bit = -1;                   ///< digital line scaler: bit within the value; -1 otherwise
  std::uint32_t scale_id = 0;
};

/// One object's raw data index in one segment.
struct RawIndex {
  std::uint32_t type = 0;
  std::uint64_t count = 0;  ///< values per chunk
  std::uint64_t bytes = 0;  ///< bytes per chunk (not DAQmx)
  bool daqmx = false;
  std::vector<DaqmxScaler> scalers;
  std::vector<std::uint32_t> widths;
};

/// How the values of a channel are turned into physical values.
struct ScaleStep {
  enum Kind { kLinear, kPolynomial } kind = kLinear;
  std::vector<double> coefficients;  ///< linear: {intercept, slope}; polynomial: c0, c1, ...
};
struct ScaleChain {
  std::optional<std::uint32_t> daqmx_scale_id;  ///< the DAQmx scaler the chain starts from
  std::vector<ScaleStep> steps;                 ///< in the order they are applied
  bool applies = false;
};

struct Object {
  std::string path;
  ObjectPath parsed;
  PropertyBag properties;
  std::optional<RawIndex> last_index;  ///< most recent raw data index (for "same as previous")
  std::size_t list_pos = kNpos;        ///< position in the current segment's object list
  // Filled by the metadata pass.
  std::uint64_t count = 0;
  std::optional<std::uint32_t> first_type;  ///< data type of the first raw data seen
  bool has_strings = false;
  bool has_daqmx_raw = false;
  bool wanted = false;
  ScaleChain scaling;
  // Filled by the decode pass.
  std::vector<double> samples;
  std::uint64_t filled = 0;
  std::optional<Timestamp> origin;
};

struct ListEntry {
  std::size_t object = 0;
  bool has_data = false;
  RawIndex index;
};

/// Bounds-checked reader over [pos, end) of the file bytes.
class Cursor {
 public:
  Cursor(const unsigned char* base, std::size_t pos, std::size_t end, bool big_endian)
      : base_(base), pos_(pos), end_(end), big_endian_(big_endian) {}
  [[nodiscard]] std::size_t pos() const { return pos_; }
  [[nodiscard]] std::size_t end() const { return end_; }
  [[nodiscard]] std::size_t remaining() const { return end_ - pos_; }
  [[nodiscard]] bool has(std::size_t n) const { return n <= end_ - pos_; }
  [[nodiscard]] bool big_endian() const { return big_endian_; }
  template <typename T>
  T take() {  // caller checked has(sizeof(T))
    T v = load<T>(base_ + pos_, big_endian_);
    pos_ += sizeof(T);
    return v;
  }
  Timestamp take_timestamp() {
    Timestamp t = load_timestamp(base_ + pos_, big_endian_);
    pos_ += 16;
    return t;
  }
  std::string_view take_bytes(std::size_t n) {
    std::string_view s(reinterpret_cast<const char*>(base_ + pos_), n);
    pos_ += n;
    return s;
  }

 private:
  const unsigned char* base_;
  std::size_t pos_;
  std::size_t end_;
  bool big_endian_;
};

/// One segment's data layout, as both passes see it.
struct SegmentData {
  std::size_t lead_in = 0;  ///< byte offset of the lead-in (for messages)
  std::size_t begin = 0;    ///< first byte of raw data
  std::uint64_t size = 0;   ///< bytes of raw data
  bool big_endian = false;
  bool interleaved = false;
  bool daqmx = false;
  bool incomplete = false;           ///< next-segment offset was 0xFFFFFFFFFFFFFFFF
  std::vector<std::size_t> entries;  ///< list_ positions of the objects with data, in order
  std::uint64_t chunk_bytes = 0;
  // DAQmx buffers: rows per chunk and row width, and where each starts within a chunk.
  std::vector<std::uint64_t> buffer_rows;
  std::vector<std::uint32_t> buffer_widths;
  std::vector<std::uint64_t> buffer_offsets;
};

/// Where one object's values lie within one chunk.
struct Piece {
  std::size_t entry = 0;   ///< list_ position
  std::size_t pos = 0;     ///< byte of the first value (DAQmx: first byte of the chunk)
  std::uint64_t n = 0;     ///< number of values
  std::size_t stride = 0;  ///< bytes from one value to the next (not DAQmx)
};

/// Unsigned integer of the same size as T.
template <typename T>
using Bits = std::conditional_t<
    sizeof(T) == 1, std::uint8_t,
    std::conditional_t<sizeof(T) == 2, std::uint16_t,
                       std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;

template <typename U>
inline U byte_swap(U u) {
  if constexpr (sizeof(U) == 2) return __builtin_bswap16(u);
  if constexpr (sizeof(U) == 4) return __builtin_bswap32(u);
  if constexpr (sizeof(U) == 8) return __builtin_bswap64(u);
  return u;
}

/// The hot loop: n values of type T, `stride` bytes apart, to double. The swap is a template
/// parameter so that the compiler can vectorise both variants.
template <typename T, bool kSwap>
void convert_loop(const unsigned char* src, std::size_t stride, std::uint64_t n, double* out) {
  using U = Bits<T>;
  for (std::uint64_t i = 0; i < n; ++i) {
    U u;
    std::memcpy(&u, src + i * stride, sizeof u);
    if constexpr (kSwap) u = byte_swap(u);
    out[i] = static_cast<double>(std::bit_cast<T>(u));
  }
}

template <typename T>
void convert_values(const unsigned char* src, std::size_t stride, std::uint64_t n, bool big_endian,
                    double* out) {
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  if constexpr (std::is_same_v<T, double>) {
    if (stride == sizeof(double) && !swap) {
      std::memcpy(out, src, n * sizeof(double));
      return;
    }
  }
  if (swap) {
    convert_loop<T, true>(src, stride, n, out);
  } else {
    convert_loop<T, false>(src, stride, n, out);
  }
}

class Parser {
 public:
  Parser(std::string_view bytes, std::string_view file, const ReadOptions& options)
      : bytes_(bytes),
        base_(reinterpret_cast<const unsigned char*>(bytes.data())),
        file_(file),
        options_(options) {}

  Expected<Dataset> run() {
    SHEARREV_RETURN_IF_ERROR(walk(/*decode=*/false));
    SHEARREV_RETURN_IF_ERROR(plan_decoding());
    if (any_wanted_) {
      for (auto& o : objects_) {
        o.last_index.reset();
        o.list_pos = kNpos;
      }
      list_.clear();
      SHEARREV_RETURN_IF_ERROR(walk(/*decode=*/true));
      SHEARREV_RETURN_IF_ERROR(finish_decoding());
    }
    return assemble();
  }

 private:
  template <typename... Args>
  Error corrupt(std::size_t offset, fmt::format_string<Args...> format, Args&&... args) const {
    return Error{ErrorCode::kCorrupt,
                 fmt::format("{}: byte {}: {}", file_, offset,
                             fmt::format(format, std::forward<Args>(args)...))};
  }
  template <typename... Args>
  Error unsupported(std::size_t offset, fmt::format_string<Args...> format, Args&&... args) const {
    return Error{ErrorCode::kUnsupported,
                 fmt::format("{}: byte {}: {}", file_, offset,
                             fmt::format(format, std::forward<Args>(args)...))};
  }
  Error truncated_metadata(const Cursor& c, std::size_t need, std::string_view what) const {
    return corrupt(c.pos(), "metadata ends at byte {} while reading {}, expected {} more bytes",
                   c.end(), what, need - c.remaining());
  }

  template <typename T>
  Expected<T> read(Cursor& c, std::string_view what) const {
    if (!c.has(sizeof(T))) return truncated_metadata(c, sizeof(T), what);
    return c.take<T>();
  }

  Expected<std::string_view> read_string(Cursor& c, std::string_view what) const {
    const std::size_t at = c.pos();
    SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t length, read<std::uint32_t>(c, what));
    if (!c.has(length)) {
      return corrupt(at, "{} claims {} bytes but only {} bytes of metadata remain", what, length,
                     c.remaining());
    }
    return c.take_bytes(length);
  }

  // --- segments --------------------------------------------------------------------------------
  Status walk(bool decode) {
    std::size_t offset = 0;
    while (offset < bytes_.size()) {
      const std::size_t left = bytes_.size() - offset;
      if (left < kLeadInSize) {
        return corrupt(offset, "truncated lead-in: {} bytes left, expected a {}-byte lead-in", left,
                       kLeadInSize);
      }
      const std::string_view tag = bytes_.substr(offset, 4);
      if (tag != kSegmentTag) {
        return corrupt(offset,
                       "expected segment tag 'TDSm', found bytes {:02X} {:02X} {:02X} {:02X}",
                       static_cast<unsigned char>(tag[0]), static_cast<unsigned char>(tag[1]),
                       static_cast<unsigned char>(tag[2]), static_cast<unsigned char>(tag[3]));
      }
      const auto toc = load<std::uint32_t>(base_ + offset + 4, false);
      const bool big_endian = (toc & kTocBigEndian) != 0;
      const auto next_offset = load<std::uint64_t>(base_ + offset + 12, big_endian);
      const auto raw_offset = load<std::uint64_t>(base_ + offset + 20, big_endian);
      const std::size_t after_lead_in = offset + kLeadInSize;
      const std::uint64_t available = bytes_.size() - after_lead_in;
      const bool incomplete = next_offset == kUnknownSegmentLength;
      std::uint64_t segment_length = next_offset;
      if (incomplete) {
        segment_length = available;
      } else if (next_offset > available) {
        return corrupt(offset,
                       "truncated segment: its lead-in says {} bytes follow the lead-in, but the "
                       "file ends {} bytes after it (at byte {})",
                       next_offset, available, bytes_.size());
      }
      if (raw_offset > segment_length) {
        if (raw_offset > available) {
          return corrupt(offset,
                         "lead-in raw data offset {} points past the end of the file, which ends "
                         "{} bytes after the lead-in (at byte {})",
                         raw_offset, available, bytes_.size());
        }
        return corrupt(offset,
                       "lead-in raw data offset {} exceeds the next segment offset {}; expected "
                       "metadata to end within its segment",
                       raw_offset, next_offset);
      }
      const std::size_t data_begin = after_lead_in + static_cast<std::size_t>(raw_offset);
      const std::size_t segment_end = after_lead_in + static_cast<std::size_t>(segment_length);

      if ((toc & kTocMetaData) != 0) {
        Cursor c(base_, after_lead_in, data_begin, big_endian);
        SHEARREV_RETURN_IF_ERROR(read_metadata(c, toc, decode));
      }
      if ((toc & kTocRawData) != 0 && segment_end > data_begin) {
        SegmentData seg;
        seg.lead_in = offset;
        seg.begin = data_begin;
        seg.size = segment_end - data_begin;
        seg.big_endian = big_endian;
        seg.interleaved = (toc & kTocInterleavedData) != 0;
        seg.incomplete = incomplete;
        SHEARREV_RETURN_IF_ERROR(lay_out(seg));
        SHEARREV_RETURN_IF_ERROR(visit_pieces(seg, decode));
      }
      offset = segment_end;
    }
    return Status::ok();
  }

  // --- metadata ---------------------------------------------------------------------------------
  Status read_metadata(Cursor& c, std::uint32_t toc, bool decode) {
    if ((toc & kTocNewObjList) != 0) {
      for (const auto& e : list_) objects_[e.object].list_pos = kNpos;
      list_.clear();
    }
    const std::size_t count_at = c.pos();
    SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t n_objects,
                              read<std::uint32_t>(c, "object count"));
    // Each object takes at least a path length, a raw data index and a property count.
    if (n_objects > c.remaining() / 12) {
      return corrupt(count_at, "object count {} cannot fit in the {} bytes of metadata left",
                     n_objects, c.remaining());
    }
    for (std::uint32_t i = 0; i < n_objects; ++i) {
      const std::size_t path_at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::string_view path, read_string(c, "object path"));
      SHEARREV_ASSIGN_OR_RETURN(const std::size_t id, object_for(path, path_at));
      Object& obj = objects_[id];
      const std::size_t index_at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t header,
                                read<std::uint32_t>(c, "raw data index header"));
      std::optional<RawIndex> new_index;
      bool has_data = false;
      if (header == kIndexNoData) {
        has_data = false;
      } else if (header == kIndexSameAsPrevious) {
        if (!obj.last_index) {
          return corrupt(index_at,
                         "object {} says its raw data index is the same as in the previous "
                         "segment, but no earlier segment gave it one",
                         obj.path);
        }
        has_data = true;
      } else {
        if (obj.parsed.depth != 2) {
          return corrupt(index_at, "object {} is not a channel but has a raw data index", obj.path);
        }
        SHEARREV_ASSIGN_OR_RETURN(RawIndex index, read_raw_index(c, header, obj, index_at));
        new_index = std::move(index);
        has_data = true;
      }
      if (new_index) obj.last_index = *new_index;

      if (obj.list_pos == kNpos) {
        obj.list_pos = list_.size();
        list_.push_back(ListEntry{id, false, {}});
      }
      ListEntry& entry = list_[obj.list_pos];
      entry.has_data = has_data;
      if (has_data) entry.index = *obj.last_index;

      SHEARREV_RETURN_IF_ERROR(read_properties(c, obj, decode));
    }
    return Status::ok();
  }

  Expected<std::size_t> object_for(std::string_view path, std::size_t at) {
    auto it = by_path_.find(std::string(path));
    if (it != by_path_.end()) return it->second;
    auto parsed = parse_object_path(path);
    if (!parsed) {
      return corrupt(at, "object path \"{}\" is not /, /'group' or /'group'/'channel'", path);
    }
    Object obj;
    obj.path = std::string(path);
    obj.parsed = std::move(*parsed);
    const std::size_t id = objects_.size();
    objects_.push_back(std::move(obj));
    by_path_.emplace(std::string(path), id);
    return id;
  }

  Expected<RawIndex> read_raw_index(Cursor& c, std::uint32_t header, const Object& obj,
                                    std::size_t at) const {
    RawIndex index;
    if (header == kIndexDaqmxFormatChanging || header == kIndexDaqmxDigitalLine) {
      const bool digital = header == kIndexDaqmxDigitalLine;
      index.daqmx = true;
      SHEARREV_ASSIGN_OR_RETURN(index.type, read<std::uint32_t>(c, "DAQmx data type"));
      const std::size_t dim_at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t dimension,
                                read<std::uint32_t>(c, "DAQmx array dimension"));
      if (dimension != 1) {
        return corrupt(dim_at, "DAQmx array dimension of {} is {}, expected 1", obj.path,
                       dimension);
      }
      SHEARREV_ASSIGN_OR_RETURN(index.count, read<std::uint64_t>(c, "DAQmx chunk size"));
      const std::size_t n_at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t n_scalers,
                                read<std::uint32_t>(c, "DAQmx scaler count"));
      const std::size_t scaler_bytes = digital ? kDaqmxDigitalScalerBytes : kDaqmxFormatScalerBytes;
      if (n_scalers > c.remaining() / scaler_bytes) {
        return corrupt(n_at,
                       "DAQmx scaler count {} of {} cannot fit in the {} bytes of metadata left",
                       n_scalers, obj.path, c.remaining());
      }
      index.scalers.reserve(n_scalers);
      for (std::uint32_t k = 0; k < n_scalers; ++k) {
        const std::size_t s_at = c.pos();
        DaqmxScaler s;
        const auto code = c.take<std::uint32_t>();
        const auto type = daqmx_scaler_type(code);
        if (!type) {
          return unsupported(s_at, "DAQmx scaler {} of {} has unknown data type code {}", k,
                             obj.path, code);
        }
        s.type = *type;
        s.buffer = c.take<std::uint32_t>();
        const auto offset = c.take<std::uint32_t>();
        if (digital) {
          (void)c.take<std::uint8_t>();  // sample format bitmap
          s.byte_offset = offset / 8;
          s.bit = static_cast<int>(offset % 8);
        } else {
          (void)c.take<std::uint32_t>();  // sample format bitmap
          s.byte_offset = offset;
        }
        s.scale_id = c.take<std::uint32_t>();
        index.scalers.push_back(s);
      }
      const std::size_t w_at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t n_widths,
                                read<std::uint32_t>(c, "DAQmx raw data width count"));
      if (n_widths > c.remaining() / 4) {
        return corrupt(w_at, "DAQmx raw data width count {} of {} cannot fit in the {} bytes left",
                       n_widths, obj.path, c.remaining());
      }
      index.widths.reserve(n_widths);
      for (std::uint32_t k = 0; k < n_widths; ++k) index.widths.push_back(c.take<std::uint32_t>());
      for (std::size_t k = 0; k < index.scalers.size(); ++k) {
        const DaqmxScaler& s = index.scalers[k];
        if (s.buffer >= index.widths.size() ||
            std::uint64_t{s.byte_offset} + tds_type_size(s.type) > index.widths[s.buffer]) {
          return corrupt(at,
                         "DAQmx scaler {} of {} reads {} bytes at offset {} of raw buffer {}, "
                         "which the raw data widths ({} buffers) do not contain",
                         k, obj.path, tds_type_size(s.type), s.byte_offset, s.buffer,
                         index.widths.size());
        }
      }
      return index;
    }
    // Ordinary index: `header` is the index length; like npTDMS we do not rely on it.
    SHEARREV_ASSIGN_OR_RETURN(index.type, read<std::uint32_t>(c, "raw data type"));
    const std::size_t dim_at = c.pos();
    SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t dimension,
                              read<std::uint32_t>(c, "array dimension"));
    if (dimension != 1) {
      return corrupt(dim_at, "array dimension of {} is {}, expected 1", obj.path, dimension);
    }
    const std::size_t count_at = c.pos();
    SHEARREV_ASSIGN_OR_RETURN(index.count, read<std::uint64_t>(c, "number of values"));
    if (index.type == kTdsString) {
      SHEARREV_ASSIGN_OR_RETURN(index.bytes, read<std::uint64_t>(c, "string data size"));
      if (index.count > index.bytes / 4) {
        return corrupt(count_at, "{} holds {} strings in {} bytes, expected at least 4 bytes each",
                       obj.path, index.count, index.bytes);
      }
      return index;
    }
    const std::size_t size = tds_type_size(index.type);
    if (size == 0) {
      return unsupported(at,
                         "channel {} has raw data of type {}, which shearrev cannot read (its "
                         "size is not fixed by the TDMS format)",
                         obj.path, tds_type_name(index.type));
    }
    if (index.count > std::numeric_limits<std::uint64_t>::max() / size) {
      return corrupt(count_at, "{} values of {} bytes in {} overflow a 64-bit size", index.count,
                     size, obj.path);
    }
    index.bytes = index.count * size;
    return index;
  }

  Status read_properties(Cursor& c, Object& obj, bool decode) {
    const std::size_t count_at = c.pos();
    SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t n, read<std::uint32_t>(c, "property count"));
    // Each property takes at least a name length, a type and one byte of value.
    if (n > c.remaining() / 9) {
      return corrupt(count_at,
                     "property count {} of {} cannot fit in the {} bytes of metadata left", n,
                     obj.path, c.remaining());
    }
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::size_t at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::string_view name, read_string(c, "property name"));
      const std::size_t type_at = c.pos();
      SHEARREV_ASSIGN_OR_RETURN(const std::uint32_t type, read<std::uint32_t>(c, "property type"));
      SHEARREV_ASSIGN_OR_RETURN(std::string value,
                                read_property_value(c, type, obj, name, type_at));
      if (!decode && !obj.properties.set(std::string(name), std::move(value))) {
        return unsupported(at, "{} has more than {} properties", obj.path, kMaxPropertiesPerObject);
      }
    }
    return Status::ok();
  }

  Expected<std::string> read_property_value(Cursor& c, std::uint32_t type, const Object& obj,
                                            std::string_view name, std::size_t at) const {
    const std::size_t size = tds_type_size(type);
    if (type == kTdsString) {
      SHEARREV_ASSIGN_OR_RETURN(const std::string_view s, read_string(c, "string property value"));
      return std::string(s);
    }
    if (size == 0) {
      return unsupported(at, "property '{}' of {} has type {}, which shearrev cannot read", name,
                         obj.path, tds_type_name(type));
    }
    if (!c.has(size)) return truncated_metadata(c, size, "property value");
    switch (type) {
      case kTdsI8:
        return fmt::format("{}", c.take<std::int8_t>());
      case kTdsI16:
        return fmt::format("{}", c.take<std::int16_t>());
      case kTdsI32:
        return fmt::format("{}", c.take<std::int32_t>());
      case kTdsI64:
        return fmt::format("{}", c.take<std::int64_t>());
      case kTdsU8:
        return fmt::format("{}", c.take<std::uint8_t>());
      case kTdsU16:
        return fmt::format("{}", c.take<std::uint16_t>());
      case kTdsU32:
        return fmt::format("{}", c.take<std::uint32_t>());
      case kTdsU64:
        return fmt::format("{}", c.take<std::uint64_t>());
      case kTdsF32:
      case kTdsF32Unit:
        return fmt::format("{}", c.take<float>());
      case kTdsF64:
      case kTdsF64Unit:
        return fmt::format("{}", c.take<double>());
      case kTdsBool:
        return std::string(c.take<std::uint8_t>() != 0 ? "true" : "false");
      case kTdsTimeStamp:
        return timestamp_to_iso8601(c.take_timestamp());
      case kTdsComplexF32: {
        const float re = c.take<float>();
        const float im = c.take<float>();
        return fmt::format("{}{:+}i", re, im);
      }
      case kTdsComplexF64: {
        const double re = c.take<double>();
        const double im = c.take<double>();
        return fmt::format("{}{:+}i", re, im);
      }
      default:
        break;
    }
    return unsupported(at, "property '{}' of {} has type {}, which shearrev cannot read", name,
                       obj.path, tds_type_name(type));
  }

  // --- raw data layout ------------------------------------------------------------------------
  Status lay_out(SegmentData& seg) {
    bool any_daqmx = false;
    bool any_plain = false;
    for (std::size_t pos = 0; pos < list_.size(); ++pos) {
      const ListEntry& e = list_[pos];
      if (!e.has_data) continue;
      if (e.index.daqmx) {
        any_daqmx = true;
      } else {
        any_plain = true;
        if (e.index.count == 0) continue;
      }
      seg.entries.push_back(pos);
    }
    if (any_daqmx && any_plain) {
      return unsupported(seg.lead_in, "segment mixes DAQmx and ordinary raw data");
    }
    seg.daqmx = any_daqmx;
    if (seg.daqmx) {
      const std::vector<std::uint32_t>* widths = nullptr;
      for (std::size_t pos : seg.entries) {
        const RawIndex& index = list_[pos].index;
        if (widths == nullptr) {
          widths = &index.widths;
          seg.buffer_widths = index.widths;
          seg.buffer_rows.assign(index.widths.size(), 0);
        } else if (index.widths != *widths) {
          return corrupt(seg.lead_in,
                         "DAQmx raw data widths of {} differ from those of the other channels in "
                         "the segment",
                         objects_[list_[pos].object].path);
        }
        for (const DaqmxScaler& s : index.scalers) {
          seg.buffer_rows[s.buffer] = std::max(seg.buffer_rows[s.buffer], index.count);
        }
      }
      std::uint64_t offset = 0;
      for (std::size_t b = 0; b < seg.buffer_rows.size(); ++b) {
        seg.buffer_offsets.push_back(offset);
        std::uint64_t bytes = 0;
        if (__builtin_mul_overflow(seg.buffer_rows[b], std::uint64_t{seg.buffer_widths[b]},
                                   &bytes) ||
            !checked_add(offset, bytes)) {
          return corrupt(seg.lead_in, "DAQmx chunk size overflows a 64-bit size");
        }
      }
      seg.chunk_bytes = offset;
    } else {
      std::size_t strings = 0;
      for (std::size_t pos : seg.entries) {
        const RawIndex& index = list_[pos].index;
        if (index.type == kTdsString) ++strings;
        if (!checked_add(seg.chunk_bytes, index.bytes)) {
          return corrupt(seg.lead_in, "chunk size overflows a 64-bit size");
        }
      }
      if (seg.interleaved && strings > 0) {
        if (seg.entries.size() != 1) {
          return unsupported(seg.lead_in, "interleaved segment holds string data");
        }
        seg.interleaved = false;  // a lone string channel is stored contiguously (npTDMS)
      }
      if (seg.interleaved) {
        for (std::size_t pos : seg.entries) {
          if (list_[pos].index.count != list_[seg.entries.front()].index.count) {
            return unsupported(seg.lead_in,
                               "interleaved segment whose channels have different value counts");
          }
        }
      }
    }
    if (seg.chunk_bytes == 0) {
      return corrupt(seg.lead_in, "segment has {} bytes of raw data but its objects declare none",
                     seg.size);
    }
    return Status::ok();
  }

  /// Values of each data object in the final chunk when only `remainder` bytes of it are there.
  std::vector<std::uint64_t> final_chunk_counts(const SegmentData& seg,
                                                std::uint64_t remainder) const {
    std::vector<std::uint64_t> counts(seg.entries.size(), 0);
    if (seg.daqmx) {
      std::vector<std::uint64_t> rows(seg.buffer_rows.size(), 0);
      std::uint64_t left = remainder;
      for (std::size_t b = 0; b < rows.size(); ++b) {
        const std::uint64_t bytes = seg.buffer_rows[b] * seg.buffer_widths[b];
        if (left > bytes) {
          rows[b] = seg.buffer_rows[b];
          left -= bytes;
        } else {
          rows[b] = seg.buffer_widths[b] == 0 ? 0 : left / seg.buffer_widths[b];
          break;
        }
      }
      for (std::size_t k = 0; k < seg.entries.size(); ++k) {
        const RawIndex& index = list_[seg.entries[k]].index;
        std::uint64_t n = index.scalers.empty() ? 0 : index.count;
        for (const DaqmxScaler& s : index.scalers) n = std::min(n, rows[s.buffer]);
        counts[k] = n;
      }
      return counts;
    }
    for (std::size_t pos : seg.entries) {
      if (list_[pos].index.type == kTdsString) return counts;  // unsized: drop the partial chunk
    }
    if (seg.incomplete && !seg.interleaved) {
      std::uint64_t left = remainder;
      for (std::size_t k = 0; k < seg.entries.size(); ++k) {
        const RawIndex& index = list_[seg.entries[k]].index;
        if (left > index.bytes) {
          counts[k] = index.count;
          left -= index.bytes;
        } else {
          counts[k] = left / tds_type_size(index.type);
          break;
        }
      }
      return counts;
    }
    for (std::size_t k = 0; k < seg.entries.size(); ++k) {
      const RawIndex& index = list_[seg.entries[k]].index;
      counts[k] =
          static_cast<std::uint64_t>(detail::Uint128{index.count} * remainder / seg.chunk_bytes);
    }
    return counts;
  }

  /// Calls `f(piece)` for every object's values in every chunk of the segment.
  template <typename F>
  Status for_each_piece(const SegmentData& seg, F&& f) const {
    const std::uint64_t full_chunks = seg.size / seg.chunk_bytes;
    const std::uint64_t remainder = seg.size % seg.chunk_bytes;
    std::vector<std::uint64_t> counts(seg.entries.size());
    std::vector<std::size_t> sizes(seg.entries.size());
    for (std::size_t k = 0; k < seg.entries.size(); ++k) {
      const RawIndex& index = list_[seg.entries[k]].index;
      counts[k] = index.daqmx ? (index.scalers.empty() ? 0 : index.count) : index.count;
      sizes[k] = index.daqmx ? 0 : tds_type_size(index.type);
    }
    auto emit_chunk = [&](std::size_t chunk_begin, const std::vector<std::uint64_t>& n) -> Status {
      if (seg.daqmx) {
        for (std::size_t k = 0; k < seg.entries.size(); ++k) {
          if (n[k] > 0) SHEARREV_RETURN_IF_ERROR(f(Piece{seg.entries[k], chunk_begin, n[k], 0}));
        }
        return Status::ok();
      }
      if (seg.interleaved) {
        std::size_t row = 0;
        for (std::size_t size : sizes) row += size;
        std::size_t column = 0;
        for (std::size_t k = 0; k < seg.entries.size(); ++k) {
          if (n[k] > 0) {
            SHEARREV_RETURN_IF_ERROR(f(Piece{seg.entries[k], chunk_begin + column, n[k], row}));
          }
          column += sizes[k];
        }
        return Status::ok();
      }
      std::size_t pos = chunk_begin;
      for (std::size_t k = 0; k < seg.entries.size(); ++k) {
        const RawIndex& index = list_[seg.entries[k]].index;
        if (n[k] > 0) SHEARREV_RETURN_IF_ERROR(f(Piece{seg.entries[k], pos, n[k], sizes[k]}));
        // A partial chunk holds n[k] values of each object; a full chunk all its bytes.
        pos += (n[k] == index.count) ? static_cast<std::size_t>(index.bytes)
                                     : static_cast<std::size_t>(n[k] * sizes[k]);
      }
      return Status::ok();
    };
    for (std::uint64_t chunk = 0; chunk < full_chunks; ++chunk) {
      SHEARREV_RETURN_IF_ERROR(emit_chunk(seg.begin + chunk * seg.chunk_bytes, counts));
    }
    if (remainder > 0) {
      SHEARREV_RETURN_IF_ERROR(emit_chunk(seg.begin + full_chunks * seg.chunk_bytes,
                                          final_chunk_counts(seg, remainder)));
    }
    return Status::ok();
  }

  Status visit_pieces(const SegmentData& seg, bool decode) {
    if (!decode) {
      for (std::size_t pos : seg.entries) {
        Object& obj = objects_[list_[pos].object];
        const RawIndex& index = list_[pos].index;
        if (!obj.first_type) obj.first_type = index.daqmx ? kTdsDaqmxRaw : index.type;
        if (index.daqmx) obj.has_daqmx_raw = true;
        if (index.type == kTdsString && !index.daqmx) obj.has_strings = true;
        if (!index.daqmx && (index.type == kTdsComplexF32 || index.type == kTdsComplexF64) &&
            options_.wants(obj.parsed.channel)) {
          return unsupported(seg.lead_in,
                             "channel {} has raw data of type {}, which shearrev cannot decode; "
                             "leave it out of the channels to read",
                             obj.path, tds_type_name(index.type));
        }
      }
      return for_each_piece(seg, [&](const Piece& p) -> Status {
        Object& obj = objects_[list_[p.entry].object];
        if (!checked_add(obj.count, p.n)) {
          return corrupt(seg.lead_in, "value count of {} overflows", obj.path);
        }
        return Status::ok();
      });
    }
    return for_each_piece(seg, [&](const Piece& p) -> Status {
      Object& obj = objects_[list_[p.entry].object];
      if (!obj.wanted) return Status::ok();
      return decode_piece(seg, list_[p.entry].index, p, obj);
    });
  }

  // --- decoding -------------------------------------------------------------------------------
  Status plan_decoding() {
    std::uint64_t total = 0;
    // A requested channel's explicit time channel (kTimeChannelProperty) is decoded too.
    std::set<std::pair<std::string, std::string>> time_channels;  // (group, channel)
    for (const Object& obj : objects_) {
      if (obj.parsed.depth != 2 || obj.has_strings || !options_.wants(obj.parsed.channel)) continue;
      if (const std::string* t = obj.properties.get(std::string(kTimeChannelProperty))) {
        time_channels.emplace(obj.parsed.group, *t);
      }
    }
    for (std::size_t id = 0; id < objects_.size(); ++id) {
      Object& obj = objects_[id];
      if (obj.parsed.depth != 2 || obj.has_strings) continue;
      const bool is_time =
          !time_channels.empty() && time_channels.count({obj.parsed.group, obj.parsed.channel}) > 0;
      if (!options_.wants(obj.parsed.channel) && !is_time) continue;
      obj.wanted = true;
      any_wanted_ = true;
      SHEARREV_ASSIGN_OR_RETURN(obj.scaling, resolve_scaling(obj));
      if (!checked_add(total, obj.count)) total = std::numeric_limits<std::uint64_t>::max();
    }
    // Every value occupies at least one byte of the file, except DAQmx digital lines, which can
    // pack eight channels into one byte. More than that means scalers that overlap on purpose.
    if (total / 8 > bytes_.size()) {
      return corrupt(0, "the channels claim {} values in a file of {} bytes", total, bytes_.size());
    }
    for (Object& obj : objects_) {
      if (obj.wanted) allocate_samples(obj.samples, static_cast<std::size_t>(obj.count));
    }
    return Status::ok();
  }

  Status decode_piece(const SegmentData& seg, const RawIndex& index, const Piece& p, Object& obj) {
    // The metadata pass counted exactly these pieces, so they fit; check anyway, cheaply.
    SHEARREV_CHECK(obj.filled + p.n <= obj.samples.size(), "TDMS decode overran its count");
    double* out = obj.samples.data() + obj.filled;
    std::uint32_t type = index.type;
    const unsigned char* src = base_ + p.pos;
    std::size_t stride = p.stride;
    int bit = -1;
    if (index.daqmx) {
      const DaqmxScaler* scaler = &index.scalers.front();
      if (obj.scaling.daqmx_scale_id) {
        scaler = nullptr;
        for (const DaqmxScaler& s : index.scalers) {
          if (s.scale_id == *obj.scaling.daqmx_scale_id) scaler = &s;
        }
        if (scaler == nullptr) {
          return corrupt(seg.lead_in,
                         "{} has no DAQmx scaler with scale id {}, which its NI_Scale "
                         "properties refer to",
                         obj.path, *obj.scaling.daqmx_scale_id);
        }
      }
      type = scaler->type;
      src = base_ + p.pos + seg.buffer_offsets[scaler->buffer] + scaler->byte_offset;
      stride = seg.buffer_widths[scaler->buffer];
      bit = scaler->bit;
    }
    const bool be = seg.big_endian;
    switch (type) {
      case kTdsI8:
        convert_values<std::int8_t>(src, stride, p.n, be, out);
        break;
      case kTdsI16:
        convert_values<std::int16_t>(src, stride, p.n, be, out);
        break;
      case kTdsI32:
        convert_values<std::int32_t>(src, stride, p.n, be, out);
        break;
      case kTdsI64:
        convert_values<std::int64_t>(src, stride, p.n, be, out);
        break;
      case kTdsU8:
      case kTdsBool:
        convert_values<std::uint8_t>(src, stride, p.n, be, out);
        break;
      case kTdsU16:
        convert_values<std::uint16_t>(src, stride, p.n, be, out);
        break;
      case kTdsU32:
        convert_values<std::uint32_t>(src, stride, p.n, be, out);
        break;
      case kTdsU64:
        convert_values<std::uint64_t>(src, stride, p.n, be, out);
        break;
      case kTdsF32:
      case kTdsF32Unit:
        convert_values<float>(src, stride, p.n, be, out);
        break;
      case kTdsF64:
      case kTdsF64Unit:
        convert_values<double>(src, stride, p.n, be, out);
        break;
      case kTdsTimeStamp:
        for (std::uint64_t i = 0; i < p.n; ++i) {
          const Timestamp t = load_timestamp(src + i * stride, be);
          if (!obj.origin) obj.origin = t;
          std::int64_t ds = 0;
          const double whole =
              __builtin_sub_overflow(t.seconds, obj.origin->seconds, &ds)
                  ? static_cast<double>(t.seconds) - static_cast<double>(obj.origin->seconds)
                  : static_cast<double>(ds);
          out[i] = whole +
                   (static_cast<double>(t.fractions) - static_cast<double>(obj.origin->fractions)) *
                       0x1p-64;
        }
        break;
      default:
        return unsupported(seg.lead_in,
                           "channel {} has raw data of type {}, which shearrev cannot "
                           "decode",
                           obj.path, tds_type_name(type));
    }
    if (type == kTdsBool) {
      for (std::uint64_t i = 0; i < p.n; ++i) out[i] = out[i] != 0.0 ? 1.0 : 0.0;
    }
    if (bit >= 0) {  // digital line: one bit of the raw value
      const std::size_t size = tds_type_size(type);
      for (std::uint64_t i = 0; i < p.n; ++i) {
        std::uint64_t raw = 0;
        for (std::size_t b = 0; b < size; ++b) {
          const std::size_t at = be ? size - 1 - b : b;  // b-th least significant byte
          raw |= std::uint64_t{src[i * stride + at]} << (8 * b);
        }
        out[i] = static_cast<double>((raw >> bit) & 1u);
      }
    }
    obj.filled += p.n;
    return Status::ok();
  }

  Status finish_decoding() {
    for (Object& obj : objects_) {
      if (!obj.wanted) continue;
      SHEARREV_CHECK(obj.filled == obj.samples.size(), "TDMS decode pass disagrees with its count");
      for (const ScaleStep& step : obj.scaling.steps) {
        if (step.kind == ScaleStep::kLinear) {
          const double intercept = step.coefficients[0];
          const double slope = step.coefficients[1];
          for (double& x : obj.samples) x = x * slope + intercept;
        } else {
          const std::vector<double>& c = step.coefficients;
          for (double& x : obj.samples) {
            double y = 0.0;
            for (std::size_t i = c.size(); i-- > 0;) y = y * x + c[i];
            x = y;
          }
        }
      }
    }
    return Status::ok();
  }

  // --- NI_Scale ------------------------------------------------------------------------------
  const Object* find_object(const std::string& path) const {
    auto it = by_path_.find(path);
    return it == by_path_.end() ? nullptr : &objects_[it->second];
  }

  static bool has_scales(const PropertyBag& bag) {
    if (bag.get("NI_Number_Of_Scales") != nullptr) return true;
    for (const auto& entry : bag.entries()) {
      const std::string& k = entry.first;
      if (k.rfind("NI_Scale[", 0) == 0 && k.size() > 11 &&
          k.compare(k.size() - 11, 11, "_Scale_Type") == 0) {
        return true;
      }
    }
    return false;
  }

  Expected<ScaleChain> resolve_scaling(const Object& obj) const {
    ScaleChain chain;
    std::vector<const PropertyBag*> hierarchy{&obj.properties};
    if (const Object* g = find_object(quote_path_element(obj.parsed.group))) {
      hierarchy.push_back(&g->properties);
    }
    if (const Object* f = find_object("/")) hierarchy.push_back(&f->properties);

    const std::string* status = nullptr;
    for (const PropertyBag* bag : hierarchy) {
      if ((status = bag->get("NI_Scaling_Status")) != nullptr) break;
    }
    const bool unscaled = status != nullptr && iequals(*status, "unscaled");
    if (!(unscaled || (status == nullptr && obj.has_daqmx_raw))) return chain;
    const PropertyBag* bag = nullptr;
    for (const PropertyBag* b : hierarchy) {
      if (has_scales(*b)) {
        bag = b;
        break;
      }
    }
    if (bag == nullptr) return chain;

    auto where = [&](std::string_view key) {
      return fmt::format("{}: channel {}: property {}", file_, obj.path, key);
    };
    auto number = [&](const std::string& key) -> Expected<double> {
      const std::string* v = bag->get(key);
      if (v == nullptr) return make_error(ErrorCode::kNotFound, "{} is missing", where(key));
      auto d = parse_double(*v);
      if (!d) {
        return make_error(ErrorCode::kParse, "{} is '{}', expected a number", where(key), *v);
      }
      return *d;
    };

    std::int64_t n_scales = -1;
    if (const std::string* v = bag->get("NI_Number_Of_Scales")) {
      auto n = parse_integer(*v);
      if (!n || *n < 0) {
        return make_error(ErrorCode::kParse, "{} is '{}', expected a count",
                          where("NI_Number_Of_Scales"), *v);
      }
      n_scales = *n;
    } else {
      for (const auto& entry : bag->entries()) {
        const std::string& k = entry.first;
        if (k.rfind("NI_Scale[", 0) != 0) continue;
        std::int64_t index = 0;
        const char* begin = k.data() + 9;
        auto [ptr, ec] = std::from_chars(begin, k.data() + k.size(), index);
        if (ec == std::errc() &&
            std::string_view(ptr, k.data() + k.size() - ptr) == "]_Scale_Type") {
          n_scales = std::max(n_scales, index + 1);
        }
      }
    }
    if (n_scales <= 0) return chain;

    constexpr std::int64_t kRaw = 0xFFFFFFFF;
    std::vector<ScaleStep> reversed;
    std::vector<std::int64_t> visited;
    std::int64_t current = n_scales - 1;
    while (current != kRaw && current != -1) {
      if (current < 0 || current >= n_scales) {
        return make_error(ErrorCode::kCorrupt,
                          "{}: channel {}: NI_Scale input source {} is not a "
                          "scale index below {}",
                          file_, obj.path, current, n_scales);
      }
      if (visited.size() >= kMaxScales ||
          std::find(visited.begin(), visited.end(), current) != visited.end()) {
        return make_error(ErrorCode::kCorrupt,
                          "{}: channel {}: the NI_Scale input sources form a loop", file_,
                          obj.path);
      }
      visited.push_back(current);
      const std::string prefix = fmt::format("NI_Scale[{}]_", current);
      const std::string* type = bag->get(prefix + "Scale_Type");
      if (type == nullptr) {
        if (!obj.has_daqmx_raw) {
          return make_error(ErrorCode::kNotFound, "{} is missing", where(prefix + "Scale_Type"));
        }
        chain.daqmx_scale_id = static_cast<std::uint32_t>(current);
        break;
      }
      std::string source_key;
      ScaleStep step;
      if (*type == "Linear") {
        SHEARREV_ASSIGN_OR_RETURN(const double slope, number(prefix + "Linear_Slope"));
        SHEARREV_ASSIGN_OR_RETURN(const double intercept, number(prefix + "Linear_Y_Intercept"));
        step.kind = ScaleStep::kLinear;
        step.coefficients = {intercept, slope};
        source_key = prefix + "Linear_Input_Source";
      } else if (*type == "Polynomial") {
        std::int64_t size = 4;  // npTDMS's default when the size is not given
        if (const std::string* v = bag->get(prefix + "Polynomial_Coefficients_Size")) {
          auto n = parse_integer(*v);
          if (!n || *n < 0 || *n > static_cast<std::int64_t>(kMaxPropertiesPerObject)) {
            return make_error(ErrorCode::kParse, "{} is '{}', expected a coefficient count",
                              where(prefix + "Polynomial_Coefficients_Size"), *v);
          }
          size = *n;
        }
        step.kind = ScaleStep::kPolynomial;
        for (std::int64_t i = 0; i < size; ++i) {
          SHEARREV_ASSIGN_OR_RETURN(
              const double c, number(fmt::format("{}Polynomial_Coefficients[{}]", prefix, i)));
          step.coefficients.push_back(c);
        }
        source_key = prefix + "Polynomial_Input_Source";
      } else {
        return make_error(ErrorCode::kUnsupported,
                          "{}: channel {}: NI_Scale[{}] has scale type '{}'; shearrev applies "
                          "Linear and Polynomial scales only",
                          file_, obj.path, current, *type);
      }
      reversed.push_back(std::move(step));
      const std::string* source = bag->get(source_key);
      if (source == nullptr) break;  // the raw data
      auto next = parse_integer(*source);
      if (!next) {
        return make_error(ErrorCode::kParse, "{} is '{}', expected a scale index",
                          where(source_key), *source);
      }
      current = *next;
    }
    chain.steps.assign(reversed.rbegin(), reversed.rend());
    chain.applies = true;
    return chain;
  }

  // --- result -------------------------------------------------------------------------------
  Expected<Dataset> assemble() {
    Dataset out;
    out.format = "tdms";
    out.path = std::string(file_);
    std::unordered_map<std::string, std::size_t> block_of;
    auto block_for = [&](const std::string& group) -> Block& {
      auto it = block_of.find(group);
      if (it != block_of.end()) return out.blocks[it->second];
      block_of.emplace(group, out.blocks.size());
      out.blocks.push_back(Block{});
      out.blocks.back().name = group;
      return out.blocks.back();
    };
    for (Object& obj : objects_) {
      if (obj.parsed.depth == 0) {
        obj.properties.copy_to(out.properties);
        continue;
      }
      Block& block = block_for(obj.parsed.group);
      if (obj.parsed.depth == 1) {
        obj.properties.copy_to(block.properties);
        continue;
      }
      Channel ch;
      ch.name = obj.parsed.channel;
      ch.count = static_cast<std::size_t>(obj.count);
      obj.properties.copy_to(ch.properties);
      if (obj.first_type) {
        std::string type = tds_type_name(*obj.first_type);
        if (*obj.first_type == kTdsDaqmxRaw && obj.last_index && !obj.last_index->scalers.empty()) {
          type += " " + tds_type_name(obj.last_index->scalers.front().type);
        }
        ch.properties.set("tdms_data_type", std::move(type));
      }
      if (const std::string* unit = obj.properties.get("unit_string")) ch.unit = *unit;
      if (const std::string* inc = obj.properties.get("wf_increment")) {
        auto dt = parse_double(*inc);
        if (dt && std::isfinite(*dt) && *dt > 0.0) {
          TimeBase tb;
          tb.dt_s = *dt;
          if (const std::string* off = obj.properties.get("wf_start_offset")) {
            auto t0 = parse_double(*off);
            if (t0 && std::isfinite(*t0)) tb.t0_s = *t0;
          }
          ch.time_base = tb;
        }
      }
      if (obj.wanted) {
        ch.samples = std::move(obj.samples);
        ch.decoded = true;
        if (obj.origin) {
          ch.properties.set("tdms_timestamp_origin", timestamp_to_iso8601(*obj.origin));
          if (ch.unit.empty()) ch.unit = "s";
        }
        if (obj.scaling.applies) ch.properties.set("NI_Scaling_Status", "scaled");
      }
      block.channels.push_back(std::move(ch));
    }
    // Explicit time channels written by write_tdms: the property becomes the link when it names
    // a channel of the same group (else it stays a plain property).
    for (Block& block : out.blocks) {
      std::unordered_map<std::string, std::size_t> by_name;  // exact names, as written
      for (std::size_t k = 0; k < block.channels.size(); ++k) by_name[block.channels[k].name] = k;
      for (Channel& ch : block.channels) {
        const auto name = ch.properties.get(kTimeChannelProperty);
        if (!name || *name == ch.name || by_name.find(*name) == by_name.end()) continue;
        ch.time_channel = *name;
        ch.properties.erase(kTimeChannelProperty);
      }
    }
    return out;
  }

  std::string_view bytes_;
  const unsigned char* base_;
  std::string_view file_;
  const ReadOptions& options_;
  std::vector<Object> objects_;
  std::unordered_map<std::string, std::size_t> by_path_;
  std::vector<ListEntry> list_;  ///< the current segment's ordered object list
  bool any_wanted_ = false;
};

}  // namespace

Expected<Dataset> parse_tdms(std::string_view bytes, std::string_view file_name,
                             const ReadOptions& options) {
  return Parser(bytes, file_name, options).run();
}

Expected<Dataset> read_tdms(const std::filesystem::path& path, const ReadOptions& options) {
  // Large files are mapped rather than copied (see mapped_file.hpp).
  MappedFile mapped;
  if (mapped.map_if_large(path)) return parse_tdms(mapped.bytes(), path.string(), options);
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_tdms(bytes, path.string(), options);
}

}  // namespace shearrev::io
