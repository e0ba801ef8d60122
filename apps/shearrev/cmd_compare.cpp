// shearrev compare EXP_DIR SIM_DIR --out DIR [--radius-m A] [--critical-load-N F]
//                  [--match-tolerance FACTOR]
//
// The same shear-reversal read-off on an experiment and a simulation, side by side.
//   EXP_DIR  a `shearrev reversal` output: EXP_DIR/rates.csv and, per row, EXP_DIR/<stem>/
//            summary.json (schema shearrev.reversal.v1) and eta_rev.csv.
//   SIM_DIR  one `shearrev simulate` output (summary.json + virtual_daq.csv), or a
//            `shearrev sweep` output (sweep.json; every ok/skipped run under runs/).
// The work is lib/results/comparison_sides (both sides read off alike, the stress scale
// sigma0 = F_CL / a^2 from --critical-load-N or fitted, rates paired nearest in reduced stress
// within a factor --match-tolerance); the files are lib/results/comparison's.
//
// Writes, only after everything succeeded, each atomically:
//   DIR/comparison.json  schema shearrev.comparison.v1 (see the brief in the README section)
//   DIR/comparison.csv   one row per matched rate
//   DIR/eta_rev_experiment.csv, DIR/eta_rev_simulation.csv  strain,rate_sign,eta_rev,
//            eta_rev_stderr (relative viscosity) for every matched rate, one after another,
//            with a fifth column shear_rate_1_per_s naming the (experimental) rate of the row.
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <string>

#include "apps/shearrev/command.hpp"
#include "core/atomic_file.hpp"
#include "results/comparison.hpp"
#include "results/comparison_sides.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct CompareCommandOptions {
  std::string exp_dir;
  std::string sim_dir;
  std::string out;
  results::CompareOptions compare;
};

int run_compare(const CompareCommandOptions& o) {
  const results::CompareOptions& c = o.compare;
  if (!(c.match_tolerance > 1.0) || (c.radius_m && !(*c.radius_m > 0.0)) ||
      (c.critical_load_N && !(*c.critical_load_N > 0.0))) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--match-tolerance must be > 1, --radius-m and "
                                   "--critical-load-N > 0"));
  }
  const fs::path out(o.out);
  if (Status s = check_output_directory(out); !s) return report_error(s.error());
  auto comparison = results::compare(o.exp_dir, o.sim_dir, c);
  if (!comparison) return report_error(comparison.error());
  if (Status s = ensure_writable_directory(out); !s) return report_error(s.error());
  if (Status s = results::write_comparison(out, *comparison); !s) return report_error(s.error());
  for (const auto& w : comparison->warnings) report_warning(w);
  fmt::print("compare: {} rates matched, sigma0 = {:.4g} Pa ({}) -> {}\n", comparison->rates.size(),
             comparison->stress_scale.sigma0_Pa, comparison->stress_scale.source,
             (out / "comparison.json").string());
  return 0;
}

}  // namespace

Command setup_compare(CLI::App& app) {
  auto options = std::make_shared<CompareCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "compare", "Compare an experiment's reversal read-off with a simulation's (same read-off)");
  sub->add_option("exp_dir", options->exp_dir, "A `shearrev reversal` output directory")
      ->required();
  sub->add_option("sim_dir", options->sim_dir, "A `shearrev simulate` or `shearrev sweep` output")
      ->required();
  sub->add_option("--out", options->out, "Output directory")->required();
  sub->add_option("--radius-m", options->compare.radius_m,
                  "Particle radius a [m] (default: the simulation's virtual_daq radius_m)");
  sub->add_option("--critical-load-N", options->compare.critical_load_N,
                  "F_CL [N]: sigma0 = F_CL/a^2 instead of fitting sigma0");
  sub->add_option("--match-tolerance", options->compare.match_tolerance,
                  "Pair rates whose reduced stresses differ by at most this factor (default 1.5)");
  return {sub, [options] { return run_compare(*options); }};
}

}  // namespace shearrev::app
