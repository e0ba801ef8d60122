// shearrev calibrate STANDARD_FILE --profile P.toml --standard-viscosity PA_S --out NEW.toml
//
// Fits the torque gain and offset of an instrument profile from a Newtonian standard run with
// the triangle protocol (lib/calibration/newtonian.hpp), prints gain +- standard error and the
// residual, and writes a new profile atomically: today's valid_from (UTC), version + 1, and
// derived_from naming the standard file (with its SHA-256), the viscosity and the old profile.
#include <fmt/format.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>

#include "apps/shearrev/command.hpp"
#include "calibration/calibrate.hpp"
#include "calibration/newtonian.hpp"
#include "calibration/profile_toml.hpp"
#include "core/dataset.hpp"
#include "core/sha256.hpp"
#include "io/readers.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct CalibrateOptions {
  std::string standard_file;           ///< the Newtonian standard run (any readable format)
  std::string profile;                 ///< the profile to start from (strain gain, geometry)
  double standard_viscosity_Pa_s = 0;  ///< the standard's viscosity at the run temperature [Pa s]
  std::string out;                     ///< the new profile
  bool keep_auto_offset = false;       ///< write offset_V = "auto" instead of the fitted number
  std::optional<std::size_t> block;    ///< block index (default: the first with the channels)
  double skip_after_reversal_fraction = 0.2;
};

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec) && !ec) return true;
  const fs::path ca = fs::weakly_canonical(a, ec);
  if (ec) return false;
  const fs::path cb = fs::weakly_canonical(b, ec);
  return !ec && ca == cb;
}

std::string today_utc() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  return fmt::format("{:04}-{:02}-{:02}", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday);
}

int run_calibrate(const CalibrateOptions& options) {
  const fs::path input = options.standard_file;
  const fs::path out = options.out;
  if (same_file(options.profile, out) || same_file(input, out)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "{}: refusing to overwrite an input; give --out a new path",
                                   out.string()));
  }
  auto profile = calibration::load_profile(options.profile);
  if (!profile) return report_error(profile.error());
  calibration::NewtonianFitOptions fit_options{
      .standard_viscosity_Pa_s = options.standard_viscosity_Pa_s,
      .skip_after_reversal_fraction = options.skip_after_reversal_fraction};
  if (Status s = fit_options.validate(); !s) return report_error(s.error());

  const std::vector<std::string> channels = calibration::required_channels(*profile);
  auto dataset = io::read_any(input, ReadOptions{.channels = channels});
  if (!dataset) return report_error(dataset.error());
  if (dataset->blocks.empty()) {
    return report_error(
        make_error(ErrorCode::kNotFound, "{}: the file has no data blocks", input.string()));
  }
  std::size_t index = 0;
  if (options.block) {
    if (*options.block >= dataset->blocks.size()) {
      return report_error(make_error(ErrorCode::kInvalidArgument,
                                     "{}: --block {} is out of range; the file has {} block(s), "
                                     "numbered from 0",
                                     input.string(), *options.block, dataset->blocks.size()));
    }
    index = *options.block;
  } else {
    // The first block that holds every channel the profile needs (TDMS files keep other
    // groups); if none does, block 0, whose error then lists what it has.
    for (std::size_t b = 0; b < dataset->blocks.size(); ++b) {
      bool all = true;
      for (const auto& c : channels) all = all && dataset->blocks[b].find_channel(c) != nullptr;
      if (all) {
        index = b;
        break;
      }
    }
  }
  auto fit = calibration::fit_newtonian_standard(dataset->blocks[index], *profile, input.string(),
                                                 fit_options);
  if (!fit) return report_error(fit.error());
  for (const auto& w : fit->warnings) report_warning(w);

  auto hash = sha256_file(input);
  if (!hash) return report_error(hash.error());
  const std::string derived_from =
      fmt::format("shearrev calibrate {} sha256 {} standard {} Pa s from profile {}",
                  input.string(), *hash, options.standard_viscosity_Pa_s, options.profile);
  const calibration::InstrumentProfile updated = calibration::derive_profile(
      *profile, *fit, today_utc(), derived_from, options.keep_auto_offset);
  if (Status s = calibration::save_profile(updated, out); !s) return report_error(s.error());

  fmt::print("{}", fit->brief_report());
  fmt::print("previous gain {:.6e} N m/V ({:+.3g} %)\n", profile->torque.gain_N_m_per_V,
             100.0 * (fit->gain_N_m_per_V / profile->torque.gain_N_m_per_V - 1.0));
  fmt::print("wrote {} (version {}, valid from {}, offset_V {})\n", out.string(), updated.version,
             updated.valid_from,
             updated.torque.offset.automatic ? std::string("\"auto\"")
                                             : fmt::format("{}", updated.torque.offset.volts));
  return 0;
}

}  // namespace

Command setup_calibrate(CLI::App& app) {
  auto options = std::make_shared<CalibrateOptions>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Fit the torque gain and offset of a profile from a Newtonian standard run (triangle "
      "protocol) and write a new, dated profile");
  sub->add_option("standard_file", options->standard_file,
                  "The standard's run (CSV, LVM, TDMS or shearrev HDF5)")
      ->required();
  sub->add_option("--profile", options->profile, "The instrument profile to start from (TOML)")
      ->required();
  sub->add_option("--standard-viscosity", options->standard_viscosity_Pa_s,
                  "Viscosity of the standard at the run temperature [Pa s]")
      ->required();
  sub->add_option("--out", options->out, "The new profile to write (TOML, written atomically)")
      ->required();
  sub->add_flag("--keep-auto-offset", options->keep_auto_offset,
                "Write offset_V = \"auto\" (rest baseline of each run) instead of the fitted "
                "offset");
  sub->add_option("--block", options->block,
                  "Use this block (0-based; default: the first with the profile's channels)");
  sub->add_option("--skip-after-reversal", options->skip_after_reversal_fraction,
                  "Fraction of each leg left out after its reversal (default 0.2)");
  return {sub, [options] { return run_calibrate(*options); }};
}

}  // namespace shearrev::app
