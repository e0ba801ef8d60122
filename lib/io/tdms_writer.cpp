// NI TDMS writer: write_tdms (declared in io/readers.hpp). Hand-written, like the reader,
// because Debian ships no TDMS library; layout from NI's "TDMS File Format Internal Structure".
//
// What is written:
//   * the file object "/" with the dataset's properties, one group per block with the block's
//     properties, one f64 channel per channel;
//   * per channel: wf_increment and wf_start_offset (f64, seconds) when it has a uniform time
//     base, or an explicit time channel whose samples are evenly spaced
//     (core/dataset.hpp uniform_time_base); `shearrev_time_channel` (string) naming its
//     explicit time channel, so that a reader (ours) restores the link, and a non-uniform time
//     column round-trips too; unit_string when it has a unit, then its other properties as
//     strings, except
//     wf_start_time, which is written as a tdsTypeTimeStamp when it is an ISO 8601 UTC string
//     of the form the reader produces. Keys the writer derives itself (wf_increment,
//     wf_start_offset, unit_string) and the reader's own annotations (tdms_data_type,
//     tdms_timestamp_origin) are not copied;
//   * options.segment_samples > 0 splits the data into segments of that many samples per
//     channel. The first segment carries all metadata; later ones list only the channels, with
//     raw data index 0x00000000 ("same as the previous segment") while a channel's count does
//     not change, a fresh index when it does (the last, shorter segment) and 0xFFFFFFFF once a
//     channel has no more samples;
//   * options.interleaved interleaves a segment's channels sample by sample; a segment whose
//     channels hold different numbers of samples is written contiguously (TDMS cannot
//     interleave unequal counts);
//   * options.big_endian sets kTocBigEndian and writes everything after the ToC big-endian.
// The file is written to a temporary beside the target and renamed over it. Samples go out in
// bulk: a little-endian contiguous channel is one fwrite straight from its samples.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "io/tdms_format.hpp"

namespace shearrev::io {
namespace {
using namespace tdms_detail;  // NOLINT(google-build-using-namespace): internal constants

/// Appends TDMS-encoded values in one byte order.
class Encoder {
 public:
  explicit Encoder(bool big_endian) : big_endian_(big_endian) {}
  template <typename T>
  void put(T value) {
    unsigned char b[sizeof(T)];
    store<T>(b, value, big_endian_);
    out_.append(reinterpret_cast<const char*>(b), sizeof(T));
  }
  void put_string(std::string_view s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  void put_timestamp(Timestamp t) {
    unsigned char b[16];
    store_timestamp(b, t, big_endian_);
    out_.append(reinterpret_cast<const char*>(b), sizeof b);
  }
  void string_property(std::string_view name, std::string_view value) {
    put_string(name);
    put<std::uint32_t>(kTdsString);
    put_string(value);
  }
  void double_property(std::string_view name, double value) {
    put_string(name);
    put<std::uint32_t>(kTdsF64);
    put<double>(value);
  }
  [[nodiscard]] const std::string& bytes() const { return out_; }

 private:
  bool big_endian_;
  std::string out_;
};

bool derived_key(std::string_view key) {
  return key == "wf_increment" || key == "wf_start_offset" || key == "unit_string" ||
         key == "tdms_data_type" || key == "tdms_timestamp_origin" || key == kTimeChannelProperty;
}

/// The uniform time base written as wf_increment / wf_start_offset: the channel's own, else
/// that of its explicit time channel when those times are evenly spaced.
std::optional<TimeBase> written_time_base(const Block& block, const Channel& ch) {
  if (ch.time_base) return ch.time_base;
  if (ch.time_channel.empty()) return std::nullopt;
  return effective_uniform_time_base(block, ch);
}

void put_properties(Encoder& e, const Properties& properties) {
  e.put<std::uint32_t>(static_cast<std::uint32_t>(properties.size()));
  for (const auto& [k, v] : properties.entries()) e.string_property(k, v);
}

void put_channel_properties(Encoder& e, const Block& block, const Channel& ch) {
  const std::optional<TimeBase> base = written_time_base(block, ch);
  const bool link = !ch.time_channel.empty() && block.find_channel(ch.time_channel) != nullptr;
  std::uint32_t n = 0;
  if (base) n += 2;
  if (link) n += 1;
  if (!ch.unit.empty()) n += 1;
  for (const auto& entry : ch.properties.entries()) n += derived_key(entry.first) ? 0 : 1;
  e.put<std::uint32_t>(n);
  if (base) {
    e.double_property("wf_increment", base->dt_s);
    e.double_property("wf_start_offset", base->t0_s);
  }
  if (link) e.string_property(kTimeChannelProperty, block.find_channel(ch.time_channel)->name);
  if (!ch.unit.empty()) e.string_property("unit_string", ch.unit);
  for (const auto& [k, v] : ch.properties.entries()) {
    if (derived_key(k)) continue;
    if (k == "wf_start_time") {
      if (auto t = timestamp_from_iso8601(v)) {
        e.put_string(k);
        e.put<std::uint32_t>(kTdsTimeStamp);
        e.put_timestamp(*t);
        continue;
      }
    }
    e.string_property(k, v);
  }
}

void put_f64_index(Encoder& e, std::uint64_t count) {
  e.put<std::uint32_t>(kIndexLengthNumeric);
  e.put<std::uint32_t>(kTdsF64);
  e.put<std::uint32_t>(1);
  e.put<std::uint64_t>(count);
}

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f != nullptr) std::fclose(f);
  }
};

class SegmentWriter {
 public:
  SegmentWriter(std::FILE* f, const std::filesystem::path& target) : f_(f), target_(target) {}

  Status write(const void* data, std::size_t size) {
    if (size > 0 && std::fwrite(data, 1, size, f_) != size) {
      return make_error(ErrorCode::kIo, "{}: write failed: {}", target_.string(),
                        std::strerror(errno));
    }
    return Status::ok();
  }

  /// Writes `n` consecutive doubles from `first` in the given byte order.
  Status write_samples(const double* first, std::size_t n, bool big_endian) {
    if (big_endian == (std::endian::native == std::endian::big)) {
      return write(first, n * sizeof(double));
    }
    constexpr std::size_t kBlock = 1 << 16;
    buffer_.resize(kBlock * sizeof(double));
    for (std::size_t done = 0; done < n;) {
      const std::size_t m = std::min(kBlock, n - done);
      unsigned char* out = buffer_.data();
      for (std::size_t i = 0; i < m; ++i) store<double>(out + i * 8, first[done + i], big_endian);
      SHEARREV_RETURN_IF_ERROR(write(out, m * sizeof(double)));
      done += m;
    }
    return Status::ok();
  }

  /// Row-major interleaving of `columns[c][start .. start + n)`.
  Status write_interleaved(const std::vector<const double*>& columns, std::size_t n,
                           bool big_endian) {
    constexpr std::size_t kRows = 1 << 13;
    const std::size_t width = columns.size() * sizeof(double);
    buffer_.resize(kRows * width);
    for (std::size_t done = 0; done < n;) {
      const std::size_t m = std::min(kRows, n - done);
      unsigned char* out = buffer_.data();
      for (std::size_t r = 0; r < m; ++r) {
        for (std::size_t c = 0; c < columns.size(); ++c) {
          store<double>(out + r * width + c * sizeof(double), columns[c][done + r], big_endian);
        }
      }
      SHEARREV_RETURN_IF_ERROR(write(out, m * width));
      done += m;
    }
    return Status::ok();
  }

 private:
  std::FILE* f_;
  const std::filesystem::path& target_;
  std::vector<unsigned char> buffer_;
};

struct ChannelRef {
  const Channel* channel = nullptr;
  std::string path;
};

Status check_dataset(const Dataset& dataset, const std::filesystem::path& path) {
  std::set<std::string> blocks;
  for (const Block& block : dataset.blocks) {
    if (!blocks.insert(block.name).second) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: two blocks are named '{}'; TDMS group names must be unique",
                        path.string(), block.name);
    }
    std::set<std::string> channels;
    for (const Channel& ch : block.channels) {
      if (!channels.insert(ch.name).second) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: block '{}' has two channels named '{}'; TDMS channel names must be "
                          "unique within a group",
                          path.string(), block.name, ch.name);
      }
      if (ch.samples.size() < ch.count) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: channel '{}' of block '{}' holds {} of its {} samples; read it "
                          "with its samples before writing it",
                          path.string(), ch.name, block.name, ch.samples.size(), ch.count);
      }
      if (ch.time_base && !(ch.time_base->dt_s > 0.0)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: channel '{}' of block '{}' has time step dt_s = {}, expected > 0",
                          path.string(), ch.name, block.name, ch.time_base->dt_s);
      }
    }
  }
  return Status::ok();
}

Status write_segments(std::FILE* f, const std::filesystem::path& target, const Dataset& dataset,
                      const TdmsWriteOptions& options) {
  const bool be = options.big_endian;
  std::vector<ChannelRef> channels;
  std::size_t longest = 0;
  for (const Block& block : dataset.blocks) {
    for (const Channel& ch : block.channels) {
      channels.push_back({&ch, quote_path_element(block.name) + quote_path_element(ch.name)});
      longest = std::max(longest, ch.samples.size());
    }
  }
  const std::size_t per_segment =
      options.segment_samples == 0 ? std::max<std::size_t>(longest, 1) : options.segment_samples;
  const std::size_t n_segments = longest == 0 ? 1 : (longest + per_segment - 1) / per_segment;

  SegmentWriter out(f, target);
  std::vector<std::size_t> previous(channels.size(), 0);
  for (std::size_t s = 0; s < n_segments; ++s) {
    const std::size_t start = s * per_segment;
    std::vector<std::size_t> counts(channels.size());
    std::size_t data_channels = 0;
    std::size_t first_count = 0;
    bool equal = true;
    std::uint64_t data_bytes = 0;
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const std::size_t n = channels[c].channel->samples.size();
      counts[c] = n > start ? std::min(per_segment, n - start) : 0;
      if (counts[c] == 0) continue;
      if (data_channels == 0) first_count = counts[c];
      equal = equal && counts[c] == first_count;
      ++data_channels;
      data_bytes += counts[c] * sizeof(double);
    }
    const bool interleaved = options.interleaved && equal && data_channels > 0;

    Encoder meta(be);
    std::uint32_t toc = kTocMetaData;
    if (s == 0) {
      toc |= kTocNewObjList;
      meta.put<std::uint32_t>(
          static_cast<std::uint32_t>(1 + dataset.blocks.size() + channels.size()));
      meta.put_string("/");
      meta.put<std::uint32_t>(kIndexNoData);
      put_properties(meta, dataset.properties);
      std::size_t c = 0;
      for (const Block& block : dataset.blocks) {
        meta.put_string(quote_path_element(block.name));
        meta.put<std::uint32_t>(kIndexNoData);
        put_properties(meta, block.properties);
        for (const Channel& ch : block.channels) {
          meta.put_string(channels[c].path);
          if (counts[c] > 0) {
            put_f64_index(meta, counts[c]);
          } else {
            meta.put<std::uint32_t>(kIndexNoData);
          }
          put_channel_properties(meta, block, ch);
          ++c;
        }
      }
    } else {
      std::uint32_t listed = 0;
      for (std::size_t c = 0; c < channels.size(); ++c)
        listed += (counts[c] > 0 || previous[c] > 0);
      meta.put<std::uint32_t>(listed);
      for (std::size_t c = 0; c < channels.size(); ++c) {
        if (counts[c] == 0 && previous[c] == 0) continue;
        meta.put_string(channels[c].path);
        if (counts[c] == 0) {
          meta.put<std::uint32_t>(kIndexNoData);
        } else if (counts[c] == previous[c]) {
          meta.put<std::uint32_t>(kIndexSameAsPrevious);
        } else {
          put_f64_index(meta, counts[c]);
        }
        meta.put<std::uint32_t>(0);  // no properties
      }
    }
    if (data_channels > 0) toc |= kTocRawData;
    if (interleaved) toc |= kTocInterleavedData;
    if (be) toc |= kTocBigEndian;

    unsigned char lead_in[kLeadInSize];
    std::memcpy(lead_in, kSegmentTag.data(), 4);
    store<std::uint32_t>(lead_in + 4, toc, false);
    store<std::uint32_t>(lead_in + 8, kVersion, be);
    store<std::uint64_t>(lead_in + 12, meta.bytes().size() + data_bytes, be);
    store<std::uint64_t>(lead_in + 20, meta.bytes().size(), be);
    SHEARREV_RETURN_IF_ERROR(out.write(lead_in, sizeof lead_in));
    SHEARREV_RETURN_IF_ERROR(out.write(meta.bytes().data(), meta.bytes().size()));

    if (interleaved) {
      std::vector<const double*> columns;
      std::size_t rows = 0;
      for (std::size_t c = 0; c < channels.size(); ++c) {
        if (counts[c] == 0) continue;
        columns.push_back(channels[c].channel->samples.data() + start);
        rows = counts[c];
      }
      SHEARREV_RETURN_IF_ERROR(out.write_interleaved(columns, rows, be));
    } else {
      for (std::size_t c = 0; c < channels.size(); ++c) {
        if (counts[c] == 0) continue;
        SHEARREV_RETURN_IF_ERROR(
            out.write_samples(channels[c].channel->samples.data() + start, counts[c], be));
      }
    }
    previous = counts;
  }
  return Status::ok();
}

}  // namespace

Status write_tdms(const Dataset& dataset, const std::filesystem::path& path,
                  const TdmsWriteOptions& options) {
  SHEARREV_RETURN_IF_ERROR(check_dataset(dataset, path));
  return write_via_temporary(path, [&](const std::filesystem::path& tmp) -> Status {
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(tmp.c_str(), "wb"));
    if (!f) {
      return make_error(ErrorCode::kIo, "{}: cannot create output: {}", path.string(),
                        std::strerror(errno));
    }
    SHEARREV_RETURN_IF_ERROR(write_segments(f.get(), path, dataset, options));
    std::FILE* raw = f.release();
    const bool flushed = std::fflush(raw) == 0;
    const bool closed = std::fclose(raw) == 0;
    if (!flushed || !closed) {
      return make_error(ErrorCode::kIo, "{}: write failed: {}", path.string(),
                        std::strerror(errno));
    }
    return Status::ok();
  });
}

}  // namespace shearrev::io
