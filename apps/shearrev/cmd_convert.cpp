// shearrev convert IN OUT [--block N]: reads any supported file and writes it in the format that
// OUT's extension names (.csv/.tsv/.txt, .lvm, .tdms, .h5/.hdf5). The output is written
// atomically; the input is never overwritten.
//
// What survives every pair of formats (tests/apps/convert_round_trip_test.cpp): the samples,
// the units, the block and file metadata, and the time base - a uniform one (CSV
// `# sample_rate_hz`/`dt_s`/`t0_s` + a `time [s]` column, TDMS wf_increment/wf_start_offset, LVM
// X0/Delta_X, HDF5 t0_s/dt_s) or an explicit time channel (CSV time column, TDMS channel +
// `shearrev_time_channel`, LVM X column, HDF5 time_channel); an evenly spaced time channel also
// gives TDMS wf_increment and LVM Delta_X. Text formats hold no NaN: a channel without a single
// value (RepTate columns its rows never reach) is left out of CSV and LVM with a warning.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>

#include "apps/shearrev/command.hpp"
#include "core/dataset.hpp"
#include "io/readers.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct ConvertOptions {
  std::string input;   ///< any readable data file
  std::string output;  ///< the file to write; its extension chooses the format
  /// Convert only this block (0-based); needed when writing a multi-block file to CSV.
  std::optional<std::size_t> block;
};

/// True when `a` and `b` name the same file (also through links or `..`).
bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(b, ec) && fs::equivalent(a, b, ec) && !ec) return true;
  const fs::path ca = fs::weakly_canonical(a, ec);
  if (ec) return false;
  const fs::path cb = fs::weakly_canonical(b, ec);
  return !ec && ca == cb;
}

int run_convert(const ConvertOptions& options) {
  const fs::path input = options.input;
  const fs::path output = options.output;
  if (same_file(input, output)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "{}: refusing to convert a file onto itself; give a different "
                                   "output path",
                                   output.string()));
  }
  auto dataset = io::read_any(input);
  if (!dataset) return report_error(dataset.error());
  if (options.block) {
    if (*options.block >= dataset->blocks.size()) {
      return report_error(make_error(ErrorCode::kInvalidArgument,
                                     "{}: --block {} is out of range; the file has {} block(s), "
                                     "numbered from 0",
                                     input.string(), *options.block, dataset->blocks.size()));
    }
    Block kept = std::move(dataset->blocks[*options.block]);
    dataset->blocks.clear();
    dataset->blocks.push_back(std::move(kept));
  }
  std::string ext = output.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".csv" || ext == ".tsv" || ext == ".txt" || ext == ".lvm") {
    for (Block& block : dataset->blocks) {
      std::vector<Channel> kept;
      for (Channel& channel : block.channels) {
        const bool empty = channel.decoded && !channel.samples.empty() &&
                           std::none_of(channel.samples.begin(), channel.samples.end(),
                                        [](double v) { return std::isfinite(v); });
        if (empty) {
          report_warning(
              fmt::format("{}: block '{}': channel '{}' holds no value (every sample "
                          "is missing); left out of {}",
                          input.string(), block.name, channel.name, output.string()));
          continue;
        }
        kept.push_back(std::move(channel));
      }
      block.channels = std::move(kept);
    }
  }
  const Status written = io::write_any(*dataset, output);
  if (!written) return report_error(written.error());
  std::size_t channels = 0;
  for (const Block& block : dataset->blocks) channels += block.channels.size();
  fmt::print("wrote {} ({} block{}, {} channel{})\n", output.string(), dataset->blocks.size(),
             dataset->blocks.size() == 1 ? "" : "s", channels, channels == 1 ? "" : "s");
  return 0;
}

}  // namespace

Command setup_convert(CLI::App& app) {
  auto options = std::make_shared<ConvertOptions>();
  CLI::App* sub =
      app.add_subcommand("convert",
                         "Convert a data file to another format, chosen by the output extension "
                         "(.csv, .tsv, .txt, .lvm, .tdms, .h5, .hdf5)");
  sub->add_option("input", options->input, "The file to read (any format `shearrev info` reads)")
      ->required();
  sub->add_option("output", options->output, "The file to write (written atomically)")->required();
  sub->add_option("--block", options->block, "Convert only this block (0-based index)");
  return {sub, [options] { return run_convert(*options); }};
}

}  // namespace shearrev::app
