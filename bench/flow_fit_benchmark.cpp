// Speed of the flow-curve numerics, and run time against error as noise grows.
// Targets on the 2-core dev machine: 20 states x 17 points master curve < 50 ms, one
// Wyart-Cates fit of 30 points < 10 ms.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "fit/wyart_cates_fit.hpp"
#include "flow/master_curve.hpp"
#include "flow/synthetic.hpp"

namespace {
using namespace shearrev;

constexpr double kLn10 = 2.302585092994046;
double master(double lx) { return 1.0 + 0.5 * std::tanh(1.2 * (lx - 1.0)) + 0.1 * lx; }
double log10_aT(double t) { return 6000.0 / kLn10 * (1.0 / (t + 273.15) - 1.0 / 303.15); }

std::vector<flow::ShiftState> states_20x17(double noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<flow::ShiftState> states;
  for (int s = 0; s < 20; ++s) {
    flow::ShiftState st;
    st.temperature_C = 5.0 + 2.5 * s;
    st.label = std::to_string(st.temperature_C);
    for (int k = 0; k < 17; ++k) {
      const double lx = -1.0 + 3.0 * k / 16.0;
      st.x.push_back(std::pow(10.0, lx));
      st.y.push_back(std::pow(10.0, master(lx + log10_aT(st.temperature_C)) + noise * normal(rng)));
    }
    states.push_back(std::move(st));
  }
  return states;
}

/// Arg: noise in units of 1e-3 log10.
void BM_MasterCurve20x17(benchmark::State& state) {
  const double noise = state.range(0) * 1e-3;
  double err2 = 0.0;
  std::size_t n = 0;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    state.PauseTiming();
    const auto states = states_20x17(noise, seed++);
    state.ResumeTiming();
    auto result = flow::build_master_curve(states, {.reference_temperature_C = 30.0});
    benchmark::DoNotOptimize(result);
    if (!result) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    for (const auto& s : result->shifts) {
      const double e = s.log10_aT - log10_aT(s.temperature_C);
      err2 += e * e;
      ++n;
    }
  }
  state.counters["rms_log10_aT_error"] = std::sqrt(err2 / static_cast<double>(n));
}
BENCHMARK(BM_MasterCurve20x17)
    ->Arg(1)
    ->Arg(5)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond);

void BM_MasterCurve20x17Vertical(benchmark::State& state) {
  const auto states = states_20x17(0.01, 3);
  for (auto _ : state) {
    auto result =
        flow::build_master_curve(states, {.vertical = true, .reference_temperature_C = 30.0});
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_MasterCurve20x17Vertical)->Unit(benchmark::kMillisecond);

fit::WcCurve wc_curve(double phi, double noise, std::uint64_t seed, std::size_t n = 30) {
  auto curve = flow::synthetic_wc_flow_curve(
      {.volume_fraction = phi, .n_points = n, .relative_noise = noise, .seed = seed});
  return fit::WcCurve{*flow::relative_viscosity(*curve, 1.0), phi};
}

/// Arg: relative noise in per cent. Counter: rms of ln(sigma*_fit / sigma*_true).
void BM_WyartCatesFit30(benchmark::State& state) {
  const double noise = state.range(0) * 1e-2;
  double err2 = 0.0;
  std::size_t n = 0;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    state.PauseTiming();
    const std::vector<fit::WcCurve> curves = {wc_curve(0.52, noise, seed++)};
    state.ResumeTiming();
    auto result = fit::fit_wyart_cates(curves);
    benchmark::DoNotOptimize(result);
    if (!result) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    const double e = std::log(result->params.sigma_star_Pa / 10.0);
    err2 += e * e;
    ++n;
  }
  state.counters["rms_ln_sigma_star_error"] = std::sqrt(err2 / static_cast<double>(n));
}
BENCHMARK(BM_WyartCatesFit30)
    ->Arg(1)
    ->Arg(2)
    ->Arg(5)
    ->Arg(10)
    ->Arg(20)
    ->Unit(benchmark::kMillisecond);

void BM_WyartCatesFit30OneStart(benchmark::State& state) {
  const std::vector<fit::WcCurve> curves = {wc_curve(0.52, 0.02, 1)};
  for (auto _ : state) {
    auto result = fit::fit_wyart_cates(curves, {.n_starts = 1});
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_WyartCatesFit30OneStart)->Unit(benchmark::kMillisecond);

void BM_WyartCatesJoint5Phi(benchmark::State& state) {
  std::vector<fit::WcCurve> curves;
  for (int i = 0; i < 5; ++i) curves.push_back(wc_curve(0.46 + 0.02 * i, 0.02, 10 + i));
  for (auto _ : state) {
    auto result = fit::fit_wyart_cates(curves, {.fit_amplitude = true});
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_WyartCatesJoint5Phi)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
