// shearrev info FILE [--json]: what a data file holds (format, blocks, channels, units, counts,
// sampling intervals, first samples), as a table or as one JSON document.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "core/dataset.hpp"
#include "io/readers.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct InfoOptions {
  std::string file;   ///< the data file to describe
  bool json = false;  ///< print one JSON document instead of a table
};

/// Samples shown per channel.
constexpr std::size_t kFirstSamples = 10;
/// Files with at most this many samples in total (256 MiB of doubles) are read in one pass;
/// larger ones one channel name at a time, so memory stays bounded by the largest channel.
constexpr std::size_t kSinglePassSampleLimit = std::size_t{1} << 25;

/// The file's metadata (as read with metadata_only) plus the first samples of every channel
/// and its uniform time base, indexed [block][channel].
struct FileSummary {
  Dataset dataset;
  std::vector<std::vector<std::vector<double>>> first;
  /// The channel's uniform time base whichever way the file gives it: a sample rate, or an
  /// evenly spaced time column (core/dataset.hpp effective_uniform_time_base).
  std::vector<std::vector<std::optional<TimeBase>>> base;
};

void keep_first_samples(const Dataset& decoded, FileSummary& summary) {
  for (std::size_t b = 0; b < decoded.blocks.size() && b < summary.first.size(); ++b) {
    const Block& block = decoded.blocks[b];
    const auto& channels = block.channels;
    for (std::size_t c = 0; c < channels.size() && c < summary.first[b].size(); ++c) {
      if (!summary.base[b][c]) summary.base[b][c] = effective_uniform_time_base(block, channels[c]);
      if (!channels[c].decoded || !summary.first[b][c].empty()) continue;
      const std::size_t n = std::min(kFirstSamples, channels[c].samples.size());
      summary.first[b][c].assign(channels[c].samples.begin(), channels[c].samples.begin() + n);
    }
  }
}

Expected<FileSummary> summarize(const fs::path& path) {
  FileSummary summary;
  SHEARREV_ASSIGN_OR_RETURN(summary.dataset,
                            io::read_any(path, ReadOptions{.metadata_only = true}));
  std::size_t total = 0;
  std::vector<std::string> names;
  summary.first.resize(summary.dataset.blocks.size());
  summary.base.resize(summary.dataset.blocks.size());
  for (std::size_t b = 0; b < summary.dataset.blocks.size(); ++b) {
    const Block& block = summary.dataset.blocks[b];
    summary.first[b].resize(block.channels.size());
    summary.base[b].resize(block.channels.size());
    for (std::size_t c = 0; c < block.channels.size(); ++c) {
      summary.base[b][c] = block.channels[c].time_base;
    }
    for (const Channel& channel : block.channels) {
      total += channel.count;
      if (std::find(names.begin(), names.end(), channel.name) == names.end()) {
        names.push_back(channel.name);
      }
    }
  }
  if (total == 0) return summary;
  if (total <= kSinglePassSampleLimit) {
    SHEARREV_ASSIGN_OR_RETURN(const Dataset decoded, io::read_any(path));
    keep_first_samples(decoded, summary);
    return summary;
  }
  for (const std::string& name : names) {
    SHEARREV_ASSIGN_OR_RETURN(const Dataset decoded,
                              io::read_any(path, ReadOptions{.channels = {name}}));
    keep_first_samples(decoded, summary);
  }
  return summary;
}

nlohmann::ordered_json to_json(const FileSummary& summary) {
  nlohmann::ordered_json out;
  out["format"] = summary.dataset.format;
  out["properties"] = nlohmann::ordered_json::object();
  for (const auto& [key, value] : summary.dataset.properties.entries()) {
    out["properties"][key] = value;
  }
  out["blocks"] = nlohmann::ordered_json::array();
  for (std::size_t b = 0; b < summary.dataset.blocks.size(); ++b) {
    const Block& block = summary.dataset.blocks[b];
    nlohmann::ordered_json block_json;
    block_json["name"] = block.name;
    block_json["properties"] = nlohmann::ordered_json::object();
    for (const auto& [key, value] : block.properties.entries())
      block_json["properties"][key] = value;
    block_json["channels"] = nlohmann::ordered_json::array();
    for (std::size_t c = 0; c < block.channels.size(); ++c) {
      const Channel& channel = block.channels[c];
      nlohmann::ordered_json channel_json;
      channel_json["name"] = channel.name;
      channel_json["unit"] = channel.unit;
      channel_json["count"] = channel.count;
      const std::optional<TimeBase>& base = summary.base[b][c];
      channel_json["dt_s"] =
          base ? nlohmann::ordered_json(base->dt_s) : nlohmann::ordered_json(nullptr);
      channel_json["t0_s"] =
          base ? nlohmann::ordered_json(base->t0_s) : nlohmann::ordered_json(nullptr);
      channel_json["time_channel"] = channel.time_channel.empty()
                                         ? nlohmann::ordered_json(nullptr)
                                         : nlohmann::ordered_json(channel.time_channel);
      // Non-finite samples have no JSON number; nlohmann writes them as null.
      channel_json["first"] = summary.first[b][c];
      block_json["channels"].push_back(std::move(channel_json));
    }
    out["blocks"].push_back(std::move(block_json));
  }
  return out;
}

std::string format_samples(const std::vector<double>& samples) {
  std::string out;
  for (std::size_t k = 0; k < samples.size() && k < 4; ++k) {
    out += fmt::format("{}{:.6g}", k == 0 ? "" : " ", samples[k]);
  }
  if (samples.size() > 4) out += " ...";
  return out;
}

std::string time_description(const Channel& channel, const std::optional<TimeBase>& base) {
  if (base) return fmt::format("{:.6g}", base->dt_s);
  if (!channel.time_channel.empty()) return "by '" + channel.time_channel + "'";
  return "-";
}

void print_table(const fs::path& path, const FileSummary& summary) {
  const Dataset& dataset = summary.dataset;
  std::size_t channels = 0;
  for (const Block& block : dataset.blocks) channels += block.channels.size();
  fmt::print("{}\n  format: {}, {} block{}, {} channel{}\n", path.string(), dataset.format,
             dataset.blocks.size(), dataset.blocks.size() == 1 ? "" : "s", channels,
             channels == 1 ? "" : "s");
  for (const auto& [key, value] : dataset.properties.entries()) {
    fmt::print("  {}: {}\n", key, value);
  }
  for (std::size_t b = 0; b < dataset.blocks.size(); ++b) {
    const Block& block = dataset.blocks[b];
    fmt::print("\nblock {}: {}\n", b, block.name);
    for (const auto& [key, value] : block.properties.entries()) {
      fmt::print("  {}: {}\n", key, value);
    }
    std::size_t name_width = 7;
    std::size_t unit_width = 4;
    for (const Channel& channel : block.channels) {
      name_width = std::max(name_width, channel.name.size());
      unit_width = std::max(unit_width, channel.unit.size());
    }
    fmt::print("  {:<{}}  {:<{}}  {:>10}  {:>12}  {}\n", "channel", name_width, "unit", unit_width,
               "count", "dt [s]", "first samples");
    for (std::size_t c = 0; c < block.channels.size(); ++c) {
      const Channel& channel = block.channels[c];
      fmt::print("  {:<{}}  {:<{}}  {:>10}  {:>12}  {}\n", channel.name, name_width,
                 channel.unit.empty() ? "-" : channel.unit, unit_width, channel.count,
                 time_description(channel, summary.base[b][c]),
                 format_samples(summary.first[b][c]));
    }
  }
}

int run_info(const InfoOptions& options) {
  auto summary = summarize(options.file);
  if (!summary) return report_error(summary.error());
  if (options.json) {
    // Invalid UTF-8 in a name from a legacy file becomes U+FFFD rather than an exception.
    const std::string text =
        to_json(*summary).dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fputc('\n', stdout);
  } else {
    print_table(options.file, *summary);
  }
  if (std::fflush(stdout) != 0) {
    return report_error(make_error(ErrorCode::kIo, "cannot write to stdout"));
  }
  return 0;
}

}  // namespace

Command setup_info(CLI::App& app) {
  auto options = std::make_shared<InfoOptions>();
  CLI::App* sub = app.add_subcommand(
      "info",
      "Describe a data file (delimited text in any of its layouts, LVM, TDMS, shearrev HDF5, "
      "TRIOS, RheoCompass, RepTate): blocks, channels, units, sample counts, sampling "
      "intervals and the first samples; on a file it cannot read, the error names the line "
      "and the layouts tried");
  sub->add_option("file", options->file, "The data file")->required();
  sub->add_flag("--json", options->json,
                "Print one JSON document: {format, properties, blocks: [{name, properties, "
                "channels: [{name, unit, count, dt_s, t0_s, time_channel, first}]}]} (dt_s "
                "whenever the channel has a uniform time base: a sample rate or an evenly "
                "spaced time column)");
  return {sub, [options] { return run_info(*options); }};
}

}  // namespace shearrev::app
