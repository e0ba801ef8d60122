// Report generation for 10 result directories (issue 5 §3 target: < 2 s): 5 per-input reversal
// directories and 5 comparison directories, copies of the test fixtures in
// tests/fixtures/report (15 figures: each drawn as SVG and PNG, plus its CSV, and the HTML).
//
//   build/<dir>/bench/bench_report --benchmark_min_time=1
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "report/report.hpp"

namespace {
namespace fs = std::filesystem;

std::vector<fs::path> make_result_dirs(const fs::path& root) {
  const fs::path fixtures = fs::path(SHEARREV_SOURCE_DIR) / "tests" / "fixtures" / "report";
  std::vector<fs::path> dirs;
  for (int k = 0; k < 5; ++k) {
    const fs::path rev = root / ("reversal_" + std::to_string(k)) / "silica_reversal_2per_s";
    fs::create_directories(rev.parent_path());
    fs::copy(fixtures / "reversal" / "silica_reversal_2per_s", rev, fs::copy_options::recursive);
    dirs.push_back(rev);
    const fs::path cmp = root / ("comparison_" + std::to_string(k));
    fs::copy(fixtures / "comparison", cmp, fs::copy_options::recursive);
    dirs.push_back(cmp);
  }
  return dirs;
}

void BM_ReportOfTenDirectories(benchmark::State& state) {
  const fs::path root =
      fs::temp_directory_path() / ("shearrev_bench_report_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const std::vector<fs::path> dirs = make_result_dirs(root);
  std::size_t figures = 0;
  for (auto _ : state) {
    auto written = shearrev::report::write_report(dirs, root / "report.html");
    if (!written) {
      state.SkipWithError(written.error().message.c_str());
      break;
    }
    figures = written->figures;
  }
  state.counters["figures"] = static_cast<double>(figures);
  fs::remove_all(root);
}
BENCHMARK(BM_ReportOfTenDirectories)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
