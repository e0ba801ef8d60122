// Issue 2 §6: read + calibrate + read-off of a 10^7-sample two-channel file in CSV, TDMS and
// HDF5, and a run-time-against-error table (error of eta_H, eta_C against the exact truth of the
// synthetic generator vs sample rate, noise and window settings).
//
// Run: build/release/bench/bench_reversal_pipeline [--benchmark_filter=...]
// The 10^7-sample files are generated once per process in $TMPDIR (about 0.6 GB in total).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "calibration/calibrate.hpp"
#include "calibration/profile_toml.hpp"
#include "io/readers.hpp"
#include "reversal/analysis.hpp"
#include "reversal/synthetic.hpp"

namespace {
namespace fs = std::filesystem;
using namespace shearrev;

const fs::path kProfilePath =
    fs::path(SHEARREV_SOURCE_DIR) / "calibration" / "ares_g2_cone25mm_0.1rad.toml";

const calibration::InstrumentProfile& profile() {
  static const calibration::InstrumentProfile p = [] {
    auto loaded = calibration::load_profile(kProfilePath);
    if (!loaded) {
      std::fprintf(stderr, "%s\n", loaded.error().message.c_str());
      std::abort();
    }
    return *loaded;
  }();
  return p;
}

// 50 kHz for 202 s (40 legs of 10 strain at 2 1/s, 1 s rest either side): 1.01e7 samples per
// channel, noise and 16-bit quantisation on.
reversal::SyntheticReversalOptions big_trace_options() {
  reversal::SyntheticReversalOptions o;
  o.sample_rate_hz = 50000.0;
  o.shear_rate_1_per_s = 2.0;
  o.legs = 40;
  o.torque_noise_V = 2e-3;
  o.strain_noise_V = 2e-4;
  o.seed = 11;
  return o;
}

const fs::path& big_file(const std::string& ext) {
  static std::map<std::string, fs::path> files;
  auto it = files.find(ext);
  if (it != files.end()) return it->second;
  static const reversal::SyntheticTrace trace = [] {
    auto t = reversal::synthesize_reversal(big_trace_options(), profile());
    if (!t) {
      std::fprintf(stderr, "%s\n", t.error().message.c_str());
      std::abort();
    }
    return std::move(t).value();
  }();
  const fs::path path = fs::temp_directory_path() / ("shearrev_bench_1e7_2ch" + ext);
  if (!fs::exists(path)) {
    // The CSV holds exactly the two channels plus `# sample_rate_hz` (no time column), as a
    // DAQ writes it; the binary formats carry the time base in their metadata.
    io::DelimitedWriteOptions csv;
    csv.write_time_column = false;
    Status s = ext == ".csv" ? io::write_delimited(trace.dataset, path, csv)
                             : io::write_any(trace.dataset, path);
    if (!s) {
      std::fprintf(stderr, "%s\n", s.error().message.c_str());
      std::abort();
    }
  }
  return files.emplace(ext, path).first->second;
}

reversal::ReversalOptions readoff_options(double eta0) {
  reversal::ReversalOptions o;
  o.eta0_Pa_s = eta0;
  return o;
}

// The whole job a lab runs: read the two channels, calibrate, read off every reversal.
void BM_ReadCalibrateReadoff(benchmark::State& state, const std::string& ext) {
  const fs::path& path = big_file(ext);
  const auto channels = calibration::required_channels(profile());
  std::size_t samples = 0;
  for (auto _ : state) {
    auto data = io::read_any(path, ReadOptions{.channels = channels});
    if (!data) {
      state.SkipWithError(data.error().message.c_str());
      return;
    }
    auto trace = calibration::calibrate_block(data->blocks.front(), profile(), path.string());
    if (!trace) {
      state.SkipWithError(trace.error().message.c_str());
      return;
    }
    auto result =
        reversal::analyze_reversals(*trace, readoff_options(big_trace_options().eta0_Pa_s));
    if (!result) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    samples = trace->time_s.size();
    benchmark::DoNotOptimize(result->summary.eta_H);
  }
  state.counters["samples_per_channel"] = static_cast<double>(samples);
  state.counters["MB"] = static_cast<double>(fs::file_size(path)) / 1e6;
}
BENCHMARK_CAPTURE(BM_ReadCalibrateReadoff, csv, std::string(".csv"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK_CAPTURE(BM_ReadCalibrateReadoff, tdms, std::string(".tdms"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_ReadCalibrateReadoff, hdf5, std::string(".h5"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// Reading alone, to separate parse cost from analysis cost.
void BM_ReadOnly(benchmark::State& state, const std::string& ext) {
  const fs::path& path = big_file(ext);
  const auto channels = calibration::required_channels(profile());
  for (auto _ : state) {
    auto data = io::read_any(path, ReadOptions{.channels = channels});
    if (!data) {
      state.SkipWithError(data.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(data->blocks.front().channels.front().samples.data());
  }
}
BENCHMARK_CAPTURE(BM_ReadOnly, csv, std::string(".csv"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK_CAPTURE(BM_ReadOnly, tdms, std::string(".tdms"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_ReadOnly, hdf5, std::string(".h5"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// The read-off alone on an in-memory calibrated trace, at 10^5 .. 10^7 samples: its cost must be
// O(n) (check the reported complexity).
void BM_ReadoffScaling(benchmark::State& state) {
  auto o = big_trace_options();
  o.legs = 40;
  o.sample_rate_hz = static_cast<double>(state.range(0)) / 202.0;
  auto trace = reversal::synthesize_reversal(o, profile());
  if (!trace) {
    state.SkipWithError(trace.error().message.c_str());
    return;
  }
  auto cal = calibration::calibrate_block(trace->dataset.blocks.front(), profile(), "memory");
  if (!cal) {
    state.SkipWithError(cal.error().message.c_str());
    return;
  }
  for (auto _ : state) {
    auto result = reversal::analyze_reversals(*cal, readoff_options(o.eta0_Pa_s));
    if (!result) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(result->summary.eta_H);
  }
  state.SetComplexityN(static_cast<benchmark::IterationCount>(cal->time_s.size()));
}
BENCHMARK(BM_ReadoffScaling)
    ->RangeMultiplier(10)
    ->Range(100000, 10000000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

// Run time against error: for each (sample rate, noise, hydrodynamic window upper bound) the
// mean absolute relative error of eta_H and eta_C over 8 seeds against the generator's exact
// window truth, and the time of calibrate + read-off. Counters carry the error.
void BM_ErrorVsSettings(benchmark::State& state) {
  const double sample_rate = static_cast<double>(state.range(0));
  const double noise_mV = static_cast<double>(state.range(1));
  const double window_hi = static_cast<double>(state.range(2)) / 100.0;
  double err_H = 0.0, err_C = 0.0;
  int runs = 0;
  for (auto _ : state) {
    err_H = err_C = 0.0;
    runs = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
      reversal::SyntheticReversalOptions o;
      o.sample_rate_hz = sample_rate;
      o.shear_rate_1_per_s = 2.0;
      o.legs = 6;
      o.torque_noise_V = noise_mV * 1e-3;
      o.strain_noise_V = noise_mV * 1e-4;
      o.seed = seed;
      auto trace = reversal::synthesize_reversal(o, profile());
      if (!trace) {
        state.SkipWithError(trace.error().message.c_str());
        return;
      }
      auto cal = calibration::calibrate_block(trace->dataset.blocks.front(), profile(), "memory");
      if (!cal) {
        state.SkipWithError(cal.error().message.c_str());
        return;
      }
      auto ro = readoff_options(o.eta0_Pa_s);
      ro.hydro_window_max_strain = window_hi;
      auto result = reversal::analyze_reversals(*cal, ro);
      if (!result) {
        state.SkipWithError(result.error().message.c_str());
        return;
      }
      // The material's eta_H and eta_C are the targets a lab wants; window bias counts as error.
      err_H += std::abs(result->summary.eta_H / trace->truth.eta_H - 1.0);
      err_C += std::abs(result->summary.eta_C / trace->truth.eta_C - 1.0);
      ++runs;
    }
  }
  state.counters["rel_err_eta_H"] = err_H / runs;
  state.counters["rel_err_eta_C"] = err_C / runs;
}
BENCHMARK(BM_ErrorVsSettings)
    ->ArgNames({"rate_hz", "noise_mV", "window_hi_x100"})
    ->ArgsProduct({{1000, 5000, 20000}, {1, 5, 20}, {10, 20}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// Run time against error with instrument lags (issue 11): first-order motor 4 ms and transducer
// 2 ms, 2 kHz, 1 mV torque / 0.2 mV strain noise, contact recovery from gamma_d = 0.1 (inside
// the window), at 2 and 5 1/s; the default read-off (measured rate, lag corrected) against the
// nominal-rate read-off with the 5-tau mask. Error against the material's window mean (the
// truth both estimate); counters: mean and worst relative error of eta_H and eta_C over 8 seeds,
// and the mean |error| / reported standard error.
void BM_LagErrorCorrectedVsUncorrected(benchmark::State& state) {
  const double rate = static_cast<double>(state.range(0));
  const bool corrected = state.range(1) != 0;
  calibration::InstrumentProfile lagging = profile();
  lagging.torque.time_constant_s = 2e-3;
  lagging.torque.time_constant_given = true;
  double err_H = 0.0, err_C = 0.0, worst_H = 0.0, worst_C = 0.0, z_H = 0.0;
  int runs = 0;
  for (auto _ : state) {
    err_H = err_C = worst_H = worst_C = z_H = 0.0;
    runs = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
      const reversal::SyntheticReversalOptions o{
          .shear_rate_1_per_s = rate,
          .legs = 6,
          .sample_rate_hz = 2000.0,
          .recovery_delay_strain = 0.1,
          .motor_response = reversal::MotorResponse::kFirstOrder,
          .motor_lag_s = 4e-3,
          .torque_noise_V = 1e-3,
          .strain_noise_V = 0.2e-3,
          .seed = seed};
      auto trace = reversal::synthesize_reversal(o, lagging);
      if (!trace) {
        state.SkipWithError(trace.error().message.c_str());
        return;
      }
      auto cal = calibration::calibrate_block(trace->dataset.blocks.front(), lagging, "memory");
      if (!cal) {
        state.SkipWithError(cal.error().message.c_str());
        return;
      }
      auto ro = readoff_options(o.eta0_Pa_s);
      if (!corrected) {
        ro.rate_normalisation = reversal::RateNormalisation::kNominal;
        ro.lag_correction = false;
      }
      auto result = reversal::analyze_reversals(*cal, ro);
      if (!result) {
        state.SkipWithError(result.error().message.c_str());
        return;
      }
      const double eh = std::abs(result->summary.eta_H / trace->truth.eta_H_material - 1.0);
      const double ec = std::abs(result->summary.eta_C / trace->truth.eta_C_material - 1.0);
      err_H += eh;
      err_C += ec;
      worst_H = std::max(worst_H, eh);
      worst_C = std::max(worst_C, ec);
      z_H += std::abs(result->summary.eta_H - trace->truth.eta_H_material) /
             result->summary.eta_H_stderr;
      ++runs;
    }
  }
  state.counters["rel_err_eta_H"] = err_H / runs;
  state.counters["worst_eta_H"] = worst_H;
  state.counters["rel_err_eta_C"] = err_C / runs;
  state.counters["worst_eta_C"] = worst_C;
  state.counters["abs_z_eta_H"] = z_H / runs;
}
BENCHMARK(BM_LagErrorCorrectedVsUncorrected)
    ->ArgNames({"rate", "corrected"})
    ->ArgsProduct({{2, 5}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
