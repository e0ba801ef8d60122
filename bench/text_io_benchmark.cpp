// Throughput of the text readers and writers (delimited text and LVM) on in-memory files of
// two channels. The requirement is 10^7 rows of CSV parsed in < 2 s; run with
// `bench_text_io --benchmark_filter=ParseDelimited/10000000` for that size.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "io/readers.hpp"
#include "io/text_common.hpp"

namespace {
using namespace shearrev;

std::string make_csv(std::size_t rows, char separator, bool decimal_comma) {
  std::string text = "# sample_rate_hz: 1000\ntime [s]";
  text += separator;
  text += "stress [Pa]\n";
  text.reserve(rows * 26 + 64);
  for (std::size_t k = 0; k < rows; ++k) {
    const std::size_t start = text.size();
    io::detail::append_number(text, static_cast<double>(k) * 1e-3, 10);
    text += separator;
    io::detail::append_number(text, 1234.5678 * std::sin(static_cast<double>(k) * 1e-3), 10);
    if (decimal_comma) {
      for (std::size_t j = start; j < text.size(); ++j) {
        if (text[j] == '.') text[j] = ',';
      }
    }
    text += '\n';
  }
  return text;
}

Dataset make_dataset(std::size_t rows) {
  Dataset d;
  Block b;
  b.name = "bench";
  for (const char* name : {"stress", "strain"}) {
    Channel c;
    c.name = name;
    c.samples.resize(rows);
    for (std::size_t k = 0; k < rows; ++k) c.samples[k] = std::sin(static_cast<double>(k) * 1e-3);
    c.count = rows;
    c.decoded = true;
    c.time_base = TimeBase{.t0_s = 0.0, .dt_s = 1e-3};
    b.channels.push_back(std::move(c));
  }
  d.blocks.push_back(std::move(b));
  return d;
}

void BM_ParseDelimited(benchmark::State& state) {
  const std::string text = make_csv(static_cast<std::size_t>(state.range(0)), ',', false);
  for (auto _ : state) {
    auto d = io::parse_delimited(text, "bench.csv");
    benchmark::DoNotOptimize(d);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseDelimited)->Arg(100000)->Arg(10000000)->Unit(benchmark::kMillisecond);

void BM_ParseDelimitedDecimalComma(benchmark::State& state) {
  const std::string text = make_csv(static_cast<std::size_t>(state.range(0)), ';', true);
  for (auto _ : state) {
    auto d = io::parse_delimited(text, "bench.csv");
    benchmark::DoNotOptimize(d);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseDelimitedDecimalComma)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_ParseDelimitedMetadataOnly(benchmark::State& state) {
  const std::string text = make_csv(static_cast<std::size_t>(state.range(0)), ',', false);
  const ReadOptions options{.metadata_only = true};
  for (auto _ : state) {
    auto d = io::parse_delimited(text, "bench.csv", options);
    benchmark::DoNotOptimize(d);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseDelimitedMetadataOnly)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_WriteDelimited(benchmark::State& state) {
  const Dataset d = make_dataset(static_cast<std::size_t>(state.range(0)));
  const auto path = std::filesystem::temp_directory_path() / "shearrev_bench_text_io.csv";
  for (auto _ : state) {
    auto status = io::write_delimited(d, path, {.significant_digits = 17});
    benchmark::DoNotOptimize(status);
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteDelimited)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_WriteAndParseLvm(benchmark::State& state) {
  const Dataset d = make_dataset(static_cast<std::size_t>(state.range(0)));
  const auto path = std::filesystem::temp_directory_path() / "shearrev_bench_text_io.lvm";
  for (auto _ : state) {
    auto status = io::write_lvm(d, path);
    auto back = io::read_lvm(path);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(back);
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteAndParseLvm)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
