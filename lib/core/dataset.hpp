#pragma once
/// The one data model every reader produces and every later stage consumes.
///
/// A file becomes a Dataset: a list of Blocks (a CSV file, an LVM segment, a TDMS group, an HDF5
/// group, a TRIOS step ...). Each Block has string properties and Channels. A Channel holds its
/// samples as double, its unit as written in the file, and a time base: either uniform
/// (t0 + k*dt) or the name of an explicit time channel in the same block.
///
/// Readers may leave channels undecoded (ReadOptions::channels): such a channel still reports
/// its name, unit and `count`, but `samples` is empty and `decoded` is false.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/status.hpp"

namespace shearrev {

/// Ordered string key/value pairs (order as in the file; keys unique, later set() replaces).
class Properties {
 public:
  using Entry = std::pair<std::string, std::string>;
  void set(std::string key, std::string value);
  /// Removes `key`; false when it was absent.
  bool erase(std::string_view key);
  [[nodiscard]] std::optional<std::string> get(std::string_view key) const;
  /// Parses the value as a double (accepting a decimal comma); nullopt if absent or not numeric.
  [[nodiscard]] std::optional<double> get_number(std::string_view key) const;
  [[nodiscard]] bool contains(std::string_view key) const { return get(key).has_value(); }
  [[nodiscard]] const std::vector<Entry>& entries() const { return entries_; }
  [[nodiscard]] bool empty() const { return entries_.empty(); }
  [[nodiscard]] std::size_t size() const { return entries_.size(); }

 private:
  std::vector<Entry> entries_;
};

/// Uniform sampling: sample k is at t0_s + k * dt_s (seconds).
struct TimeBase {
  double t0_s = 0.0;  ///< time of the first sample [s]
  double dt_s = 0.0;  ///< sampling interval [s], > 0
};

struct Channel {
  std::string name;  ///< as written in the file
  /// SI when the reader converted it (core/units.hpp; then properties["original_unit"] holds the
  /// unit as written), else as written in the file ("" when none).
  std::string unit;
  std::vector<double> samples;        ///< decoded samples; empty when not decoded
  std::size_t count = 0;              ///< number of samples in the file (even if not decoded)
  bool decoded = false;               ///< true when `samples` holds all `count` samples
  std::optional<TimeBase> time_base;  ///< uniform sampling, when the file gives it
  std::string time_channel;           ///< name of an explicit time channel in the same block
  Properties properties;              ///< per-channel metadata (TDMS properties, LVM header ...)
};

/// A decoded channel holding `samples` (count = samples.size()); `unit` as for Channel::unit.
[[nodiscard]] Channel make_channel(std::string name, std::vector<double> samples,
                                   std::string unit = "");

struct Block {
  std::string name;
  Properties properties;
  std::vector<Channel> channels;

  /// Exact name match first, then case-insensitive; nullptr when absent.
  [[nodiscard]] const Channel* find_channel(std::string_view name) const;
  [[nodiscard]] Channel* find_channel(std::string_view name);
  /// Comma-separated list of channel names, for "channel X not found; the file has: ..." errors
  /// (each through printable_name, so the message stays one line).
  [[nodiscard]] std::string channel_list() const;
};

/// `name` for an error message: control characters (a newline in a channel name read from a
/// file, say) as \xNN, so a message naming it stays one line.
[[nodiscard]] std::string printable_name(std::string_view name);

struct Dataset {
  std::string format;     ///< "csv", "lvm", "tdms", "hdf5", ...
  std::string path;       ///< the file it came from
  Properties properties;  ///< file-level metadata
  std::vector<Block> blocks;
};

/// What a reader should decode. Empty `channels` = everything.
struct ReadOptions {
  /// Channel names to decode (exact or case-insensitive match). Others keep name, unit and
  /// count but no samples. Explicit time channels that a requested channel refers to are
  /// decoded too.
  std::vector<std::string> channels;
  /// Decode no samples at all (for `shearrev info` on huge files); counts are still filled.
  bool metadata_only = false;
  /// Threads a reader may use to decode large text files (line-aligned chunks parsed in
  /// parallel; the result is the same bit for bit). 0: every hardware thread.
  unsigned threads = 0;

  [[nodiscard]] bool wants(std::string_view channel_name) const;
};

/// The times [s] of every sample of `channel` in `block`: from its uniform time base, else from
/// its explicit time channel. Error when neither is available or lengths differ.
[[nodiscard]] Expected<std::vector<double>> sample_times(const Block& block, const Channel& channel,
                                                         std::string_view file_for_errors);

/// The uniform time base of sample times `times` [s] when they are evenly spaced: at least 2
/// samples, dt = (t_last - t_first) / (n - 1) > 0 and finite, and every t_k within
/// max(1e-3 dt, 4e-9 |t_k|) of t_first + k dt; nullopt otherwise. The tolerance admits the
/// rounding of times printed with 9 or more significant digits (shearrev writes 10; 5e-10 |t|
/// at 9) and of clocks counted in float64; it rejects jitter above a thousandth of an interval,
/// or above what the printed digits could resolve anyway when |t| / dt exceeds 2.5e5.
[[nodiscard]] std::optional<TimeBase> uniform_time_base(std::span<const double> times);

/// The uniform time base of `channel` in `block`, whichever way the file gives it: its own
/// `time_base`; else the evenly spaced samples of its explicit time channel; else, when it is
/// itself the time channel of another channel, its own evenly spaced samples. nullopt when
/// none applies or the samples needed are not decoded.
[[nodiscard]] std::optional<TimeBase> effective_uniform_time_base(const Block& block,
                                                                  const Channel& channel);

/// Finds a channel or returns an error that names the file, the block and lists the channels
/// that are there.
[[nodiscard]] Expected<const Channel*> require_channel(const Block& block, std::string_view name,
                                                       std::string_view file_for_errors);

}  // namespace shearrev
