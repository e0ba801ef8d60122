// The reversal result files written and read back (lib/results/reversal_run.hpp): every
// ReversalOptions field survives provenance, and summary.json / rates.csv read back to the
// values that were written.
#include "results/reversal_run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "results/eta_rev_curve.hpp"
#include "results/rates_table.hpp"
#include "reversal/trace_builder.hpp"
#include "test_paths.hpp"

namespace shearrev::results {
namespace {

// Moves every field away from its default (what the field list reaches, the round trip must
// carry back).
struct Perturb {
  int k = 0;
  void operator()(std::string_view, double& v) { v = v + 0.125 * (++k); }
  void operator()(std::string_view, std::optional<double>& v) { v = 1.5 + (++k); }
  void operator()(std::string_view, bool& v) { v = !v; }
  void operator()(std::string_view, int& v) { v = v + (++k); }
  void operator()(std::string_view, std::size_t& v) { v = v + static_cast<std::size_t>(++k); }
  void operator()(std::string_view, reversal::RateNormalisation& v) {
    v = v == reversal::RateNormalisation::kMeasured ? reversal::RateNormalisation::kNominal
                                                    : reversal::RateNormalisation::kMeasured;
  }
  void operator()(std::string_view, reversal::AcrossReversalErrors& v) {
    v = v == reversal::AcrossReversalErrors::kSpread
            ? reversal::AcrossReversalErrors::kSpreadOrPooled
            : reversal::AcrossReversalErrors::kSpread;
  }
};

TEST(ReversalOptionsProvenance, HoldsEveryFieldAndReadsItBack) {
  reversal::ReversalOptions o;
  reversal::ReversalOptions::visit(o, Perturb{});
  const nlohmann::json j = reversal_options_json(o);
  int visited = 0;
  reversal::ReversalOptions::visit(o, [&](std::string_view name, const auto&) {
    ++visited;
    const auto dot = name.find('.');
    const bool present =
        dot == std::string_view::npos
            ? j.contains(std::string(name))
            : j[std::string(name.substr(0, dot))].contains(std::string(name.substr(dot + 1)));
    EXPECT_TRUE(present) << name;
  });
  EXPECT_GE(visited, 32);
  auto back = reversal_options_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  // Every perturbed field came back: the re-written provenance is identical.
  EXPECT_EQ(reversal_options_json(*back), j);
  EXPECT_NE(j, reversal_options_json(reversal::ReversalOptions{}));
}

TEST(ReversalOptionsProvenance, ReadsAFileFromBeforeTheWindowBoundsHadTheirOwnKeys) {
  const nlohmann::json old = {{"hydro_window_strain", {0.02, 0.3}}, {"steady_fraction", 0.2}};
  auto o = reversal_options_from_json(old);
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_DOUBLE_EQ(o->hydro_window_min_strain, 0.02);
  EXPECT_DOUBLE_EQ(o->hydro_window_max_strain, 0.3);
  EXPECT_DOUBLE_EQ(o->steady_fraction, 0.2);
  EXPECT_EQ(o->rate_normalisation, reversal::RateNormalisation::kMeasured);  // default kept
  EXPECT_EQ(o->across_reversal_errors, reversal::AcrossReversalErrors::kSpreadOrPooled);
}

TEST(ReversalOptionsProvenance, NamesTheKeyOfAValueOfTheWrongType) {
  auto o = reversal_options_from_json({{"lag_correction", "yes"}});
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().message.find("provenance.options.lag_correction"), std::string::npos)
      << o.error().message;
  auto n = reversal_options_from_json({{"rate_normalisation", "local"}});
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("'local'"), std::string::npos) << n.error().message;
  auto a = reversal_options_from_json({{"across_reversal_errors", "pooled"}});
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("'pooled'"), std::string::npos) << a.error().message;
}

ReversalRun analysed_run() {
  reversal::testing::TraceSpec spec;
  spec.legs = 4;
  const auto built = reversal::testing::build_trace(spec);
  ReversalRun run;
  run.input_path = "run, one.csv";  // a comma: quoted in rates.csv
  run.input_sha256 = "abc";
  run.eta0 = {.eta0_Pa_s = spec.eta0, .temperature_C = 21.5, .source = "--eta0"};
  run.options.eta0_Pa_s = spec.eta0;
  auto result = reversal::analyze_reversals(built.trace, run.options);
  EXPECT_TRUE(result) << result.error().message;
  if (result) run.result = std::move(*result);
  run.calibration = CalibrationRecord::of(built.trace, "block", true);
  return run;
}

TEST(ReversalSummaryFile, ReadsBackTheValuesThatWereWritten) {
  const ReversalRun run = analysed_run();
  const auto dir = shearrev::testing::scratch_dir("results_summary");
  const auto path = (dir / "summary.json").string();
  std::ofstream(path) << reversal_summary_json(run).dump(2);
  auto f = read_reversal_summary(path);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_DOUBLE_EQ(f->eta0_Pa_s, run.eta0.eta0_Pa_s);
  ASSERT_TRUE(f->temperature_C);
  EXPECT_DOUBLE_EQ(*f->temperature_C, 21.5);
  ASSERT_EQ(f->by_rate.size(), run.result.by_rate.size());
  const reversal::ReversalSummary& a = run.result.by_rate[0];
  const reversal::ReversalSummary& b = f->by_rate[0];
  EXPECT_EQ(a.n_reversals, b.n_reversals);
  EXPECT_DOUBLE_EQ(a.shear_rate_1_per_s, b.shear_rate_1_per_s);
  EXPECT_DOUBLE_EQ(a.eta_H, b.eta_H);
  EXPECT_DOUBLE_EQ(a.eta_H_stderr, b.eta_H_stderr);
  EXPECT_DOUBLE_EQ(a.eta_H_stderr_systematic, b.eta_H_stderr_systematic);
  EXPECT_DOUBLE_EQ(a.eta_inf, b.eta_inf);
  EXPECT_DOUBLE_EQ(a.eta_C_stderr_statistical, b.eta_C_stderr_statistical);
  ASSERT_TRUE(f->options_json);
  auto options = reversal_options_from_json(*f->options_json);
  ASSERT_TRUE(options) << options.error().message;
  EXPECT_EQ(reversal_options_json(*options), reversal_options_json(run.options));
  std::filesystem::remove_all(dir);
}

TEST(ReversalSummaryFile, ReadsBackEveryReversalRecordAndTheDisplayedParts) {
  const ReversalRun run = analysed_run();
  nlohmann::json j = reversal_summary_json(run);
  auto f = parse_reversal_summary(j.dump(), "summary.json");
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_EQ(f->reversals.size(), run.result.reversals.size());
  ASSERT_FALSE(f->reversals.empty());
  for (std::size_t k = 0; k < f->reversals.size(); ++k) {
    const reversal::ReversalRecord& a = run.result.reversals[k];
    const reversal::ReversalRecord& b = f->reversals[k];
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.used, b.used);
    EXPECT_DOUBLE_EQ(a.time_s, b.time_s);
    EXPECT_DOUBLE_EQ(a.eta_H, b.eta_H);
    EXPECT_DOUBLE_EQ(a.eta_C_stderr_systematic, b.eta_C_stderr_systematic);
    EXPECT_DOUBLE_EQ(a.window_start_strain, b.window_start_strain);
    EXPECT_DOUBLE_EQ(a.leg_strain, b.leg_strain);
    EXPECT_EQ(a.diagnostics.masked_samples, b.diagnostics.masked_samples);
    EXPECT_EQ(a.diagnostics.hydro_samples, b.diagnostics.hydro_samples);
    EXPECT_DOUBLE_EQ(a.diagnostics.origin_strain, b.diagnostics.origin_strain);
  }
  EXPECT_DOUBLE_EQ(f->summary.eta_H, run.result.summary.eta_H);
  EXPECT_EQ(f->eta0_source, "--eta0");
  ASSERT_EQ(f->input_sha256.size(), 1U);
  EXPECT_EQ(f->input_sha256[0], "abc");
  EXPECT_EQ(f->warnings, run.result.warnings);
  EXPECT_EQ(reversal_provenance_json(*f)["eta0_source"], "--eta0");
  // A record value of the wrong type is one line naming the record and the key.
  j["reversals"][0]["diagnostics"]["masked_samples"] = -1;
  auto bad = parse_reversal_summary(j.dump(), "d/summary.json");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("d/summary.json: reversals[0].diagnostics.masked_samples"),
            std::string::npos)
      << bad.error().message;
}

TEST(ReversalSummaryFile, RefusesAnotherSchemaNamingTheFile) {
  const auto dir = shearrev::testing::scratch_dir("results_schema");
  const auto path = (dir / "summary.json").string();
  std::ofstream(path) << R"({"schema": "shearrev.simulation.v1"})";
  auto f = read_reversal_summary(path);
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find(path), std::string::npos);
  EXPECT_NE(f.error().message.find("shearrev.reversal.v1"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(RatesCsv, ReadsBackEveryColumnWithQuotedNamesAndEmptyErrors) {
  ReversalRun run = analysed_run();
  ReversalRun single = analysed_run();
  single.input_path = "single.csv";
  single.result.by_rate[0].eta_H_stderr = std::nan("");  // as with one reversal
  const std::string csv = rates_csv({&run, &single});
  EXPECT_TRUE(looks_like_rates_table(csv));
  auto table = parse_rates_table(csv, "rates.csv");
  ASSERT_TRUE(table) << table.error().message;
  ASSERT_EQ(table->rows.size(), 2u);
  EXPECT_EQ(table->rows[0].input, "run, one.csv");
  EXPECT_EQ(table->rows[1].input, "single.csv");
  EXPECT_DOUBLE_EQ(table->rows[0].temperature_C, 21.5);
  // Every number as written: csv_cell's 10 significant digits, so 1e-9 relative.
  const reversal::ReversalSummary& s = run.result.by_rate[0];
  const RatesRow& r = table->rows[0];
  const auto near = [](double got, double want) {
    EXPECT_NEAR(got, want, 1e-9 * std::abs(want)) << got << " vs " << want;
  };
  near(r.eta0_Pa_s, run.eta0.eta0_Pa_s);
  near(r.shear_rate_1_per_s, s.shear_rate_1_per_s);
  EXPECT_EQ(r.n_reversals, s.n_reversals);
  near(r.eta_inf, s.eta_inf);
  near(r.eta_inf_stderr, s.eta_inf_stderr);
  near(r.eta_H, s.eta_H);
  near(r.eta_H_stderr, s.eta_H_stderr);
  near(r.eta_C, s.eta_C);
  near(r.eta_C_stderr, s.eta_C_stderr);
  EXPECT_TRUE(std::isnan(table->rows[1].eta_H_stderr));
}

TEST(RatesCsv, ReadsTheFileFromDiskNamingItInErrors) {
  const auto dir = std::filesystem::temp_directory_path() / "shearrev_rates_table_test";
  std::filesystem::create_directories(dir);
  ReversalRun run = analysed_run();
  {
    std::ofstream(dir / "rates.csv") << rates_csv({&run});
    std::ofstream(dir / "bad.csv") << rates_csv({&run}) << "x,1,2,3,zz,5,6,7,8,9,10\n";
  }
  auto table = read_rates_table(dir / "rates.csv");
  ASSERT_TRUE(table) << table.error().message;
  EXPECT_EQ(table->rows.size(), run.result.by_rate.size());
  auto bad = read_rates_table(dir / "bad.csv");
  ASSERT_FALSE(bad);
  const std::string where =
      "bad.csv:" + std::to_string(2 + run.result.by_rate.size()) + ": column 'n_reversals'";
  EXPECT_NE(bad.error().message.find(where), std::string::npos) << bad.error().message;
  auto missing = read_rates_table(dir / "none.csv");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("none.csv"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(EtaRevCsv, ReadsBackEveryBinOfBothRateSigns) {
  const ReversalRun run = analysed_run();
  ASSERT_FALSE(run.result.curves.empty());
  auto curves = parse_eta_rev_curve(reversal_curve_csv(run.result), "eta_rev.csv");
  ASSERT_TRUE(curves) << curves.error().message;
  ASSERT_EQ(curves->size(), run.result.curves.size());
  for (std::size_t c = 0; c < curves->size(); ++c) {
    const reversal::ReversalCurve& want = run.result.curves[c];
    const reversal::ReversalCurve& got = (*curves)[c];
    EXPECT_EQ(got.rate_sign, want.rate_sign);
    ASSERT_EQ(got.bins.size(), want.bins.size());
    // csv_cell's 10 significant digits: 1e-9 relative; a value that is not finite (the error of
    // a bin one reversal reaches) is an empty cell and reads back as NaN.
    const auto same = [](double got_value, double want_value) {
      if (!std::isfinite(want_value)) {
        EXPECT_TRUE(std::isnan(got_value)) << got_value;
      } else {
        EXPECT_NEAR(got_value, want_value, 1e-9 * std::abs(want_value));
      }
    };
    for (std::size_t k = 0; k < got.bins.size(); ++k) {
      same(got.bins[k].strain, want.bins[k].strain);
      same(got.bins[k].mean, want.bins[k].mean);
      same(got.bins[k].standard_error, want.bins[k].standard_error);
      EXPECT_EQ(got.bins[k].count, want.bins[k].count);
      EXPECT_EQ(got.bins[k].n_reversals, want.bins[k].n_reversals);
    }
  }
  // Written again from what was read: the same text (the compare command relies on it).
  reversal::ReversalResult again;
  again.curves = *curves;
  EXPECT_EQ(reversal_curve_csv(again), reversal_curve_csv(run.result));
}

TEST(EtaRevCsv, NamesTheLineOfABadRateSignOrCount) {
  const std::string header = "strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals\n";
  auto sign = parse_eta_rev_curve(header + "0.01,1,2,0.1,5,2\n0.02,0,2,0.1,5,2\n", "e.csv");
  ASSERT_FALSE(sign);
  EXPECT_NE(sign.error().message.find("e.csv:3: column 'rate_sign'"), std::string::npos)
      << sign.error().message;
  auto count = parse_eta_rev_curve(header + "0.01,-1,2,0.1,2.5,2\n", "e.csv");
  ASSERT_FALSE(count);
  EXPECT_NE(count.error().message.find("e.csv:2: column 'count'"), std::string::npos)
      << count.error().message;
  auto missing = parse_eta_rev_curve("strain,eta_rev\n0.01,2\n", "e.csv");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("rate_sign"), std::string::npos);
  // Empty cells are values that are not finite, not errors.
  auto empty = parse_eta_rev_curve(header + "0.01,1,,,5,1\n", "e.csv");
  ASSERT_TRUE(empty) << empty.error().message;
  EXPECT_TRUE(std::isnan((*empty)[0].bins[0].mean));
}

TEST(EtaRevCsv, CompareMatchedCurvesReadBackPerRateSign) {
  const ReversalRun run = analysed_run();
  const auto dir = std::filesystem::temp_directory_path() / "shearrev_matched_curves_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "m.csv") << matched_curves_header()
                               << matched_curve_rows(run.result.curves, 2.5);
  auto back = read_matched_curves(dir / "m.csv");
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), run.result.curves.size());
  for (std::size_t c = 0; c < back->size(); ++c) {
    EXPECT_EQ((*back)[c].rate_sign, run.result.curves[c].rate_sign);
    ASSERT_EQ((*back)[c].bins.size(), run.result.curves[c].bins.size());
    EXPECT_NEAR((*back)[c].bins.back().strain, run.result.curves[c].bins.back().strain,
                1e-9 * run.result.curves[c].bins.back().strain);
  }
}

}  // namespace
}  // namespace shearrev::results
