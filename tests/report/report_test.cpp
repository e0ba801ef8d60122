#include "report/report.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.hpp"
#include "results/table.hpp"
#include "test_paths.hpp"

namespace shearrev::report {
namespace {
using results::read_table;
namespace fs = std::filesystem;

// Fixtures (tests/fixtures/report): reversal/ is the output of
//   shearrev reversal data/example/silica_reversal_2per_s.csv
//     --profile calibration/ares_g2_cone25mm_0.1rad.toml --eta0 0.98 --out reversal
// without calibrated.h5 (2.4 MB); comparison/ is hand-written after the comparison contract.
// eta0/, mastercurve/ and onset/ are the outputs of `shearrev eta0`, `shearrev mastercurve` and
// `shearrev onset` on the small synthetic inputs of make_flow_fixtures.py (see there).
fs::path fixture(const std::string& name) { return testing::fixtures_dir() / "report" / name; }

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

TEST(FormatUncertain, RoundsTheValueToTwoSignificantDigitsOfTheError) {
  EXPECT_EQ(format_uncertain(19.99886413, 0.008632889886), "19.9989 ± 0.0086");
  EXPECT_EQ(format_uncertain(50.0, 1.234), "50.0 ± 1.2");
  EXPECT_EQ(format_uncertain(1234.4, 56.0), "1234 ± 56");
  EXPECT_EQ(format_uncertain(2.5, NAN), "2.5");
  EXPECT_EQ(format_uncertain(NAN, 0.1), "–");
}

TEST(Base64, EncodesTheRfc4648TestVectors) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foob"), "Zm9vYg==");
  EXPECT_EQ(base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
}

TEST(HtmlEscape, EscapesMarkupCharacters) {
  EXPECT_EQ(html_escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
}

TEST(LoadResults, ShowsATopReversalDirectoryAndItsInputDirectory) {
  auto sections = load_results({fixture("reversal")});
  ASSERT_TRUE(sections) << sections.error().message;
  ASSERT_EQ(sections->size(), 2u);
  EXPECT_EQ((*sections)[0].kind, "reversal rates");
  EXPECT_EQ((*sections)[1].kind, "shearrev.reversal.v1");
  // The per-input section has the eta_rev figure (no calibrated.h5 in the fixture: a note).
  ASSERT_EQ((*sections)[1].figures.size(), 1u);
  EXPECT_FALSE((*sections)[1].notes.empty());
  ASSERT_EQ((*sections)[1].inputs.size(), 1u);
  EXPECT_EQ((*sections)[1].inputs[0].second.size(), 64u);  // a SHA-256 in hex
}

TEST(LoadResults, EtaRevFigureMarksTheWindowsAndComponentsFromTheSummary) {
  auto sections = load_results({fixture("reversal") / "silica_reversal_2per_s"});
  ASSERT_TRUE(sections) << sections.error().message;
  const FigureSpec& spec = (*sections)[0].figures[0].spec;
  ASSERT_EQ(spec.panels.size(), 1u);
  const Panel& p = spec.panels[0];
  ASSERT_EQ(p.spans.size(), 2u);
  // hydro_window_strain = [0.01, 0.2] in the options; the latest window start is 0.0113.
  EXPECT_NEAR(p.spans[0].x_min, 0.01130, 1e-4);
  EXPECT_EQ(p.spans[0].x_max, 0.2);
  ASSERT_EQ(p.markers.size(), 2u);
  // eta_H and eta_inf of summary.json (full precision there; quoted here to 10 digits).
  EXPECT_NEAR(p.markers[0].at, 19.99886413, 1e-8);
  EXPECT_NEAR(p.markers[1].at, 50.00098593, 1e-8);
  ASSERT_EQ(p.brackets.size(), 1u);
  EXPECT_EQ(p.series.size(), 2u);  // both rate signs
}

TEST(LoadResults, ShowsAComparisonDirectory) {
  auto sections = load_results({fixture("comparison")});
  ASSERT_TRUE(sections) << sections.error().message;
  ASSERT_EQ(sections->size(), 1u);
  EXPECT_EQ((*sections)[0].figures.size(), 2u);
  EXPECT_EQ((*sections)[0].warnings.size(), 1u);
}

TEST(LoadResults, GroupsSimulationsIntoAReadOffAgainstDirectFigure) {
  auto sections = load_results({fixture("simulation_rate_0.5"), fixture("simulation_rate_2")});
  ASSERT_TRUE(sections) << sections.error().message;
  ASSERT_EQ(sections->size(), 3u);
  const Section& group = sections->back();
  EXPECT_EQ(group.kind, "simulation read-off vs direct");
  ASSERT_EQ(group.figures.size(), 1u);
  const Panel& p = group.figures[0].spec.panels.at(0);
  // Summaries written before the all-lubrication grouping existed: their `direct` counts the
  // dashpots as contact, so only that grouping is drawn (read-off eta_H, eta_C, and it).
  ASSERT_EQ(p.series.size(), 4u);
  // x = the imposed reduced rate of each run's options; y = read-off eta_H (19.2 * 1.02).
  EXPECT_EQ(p.series[0].x, (std::vector<double>{0.5, 2.0}));
  EXPECT_DOUBLE_EQ(p.series[0].y[0], 19.2 * 1.02);
  EXPECT_EQ(p.series[2].name, "hydro after: dashpots as contact");
  EXPECT_DOUBLE_EQ(p.series[2].y[1], 18.7);  // direct hydrodynamic after reversal
}

// The series named `name` of a figure panel; fails the test when there is none.
const Series* find_series(const Panel& p, const std::string& name) {
  for (const Series& s : p.series) {
    if (s.name == name) return &s;
  }
  ADD_FAILURE() << "no series '" << name << "'";
  return nullptr;
}

const FigureEntry* find_figure(const Section& sec, const std::string& name) {
  for (const FigureEntry& f : sec.figures) {
    if (f.name == name) return &f;
  }
  ADD_FAILURE() << "no figure '" << name << "' in " << sec.title;
  return nullptr;
}

/// A copy of fixture `name` in a scratch directory, without the files in `drop`.
fs::path fixture_copy(const std::string& name, const std::vector<std::string>& drop) {
  const fs::path dir = testing::scratch_dir("report_copy_" + name) / name;
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(fixture(name))) {
    if (std::find(drop.begin(), drop.end(), e.path().filename().string()) == drop.end()) {
      fs::copy_file(e.path(), dir / e.path().filename());
    }
  }
  return dir;
}

TEST(LoadResults, DrawsTheShiftLawsExactlyAsShiftLawCurveCsvTabulatesThem) {
  auto sections = load_results({fixture("mastercurve")});
  ASSERT_TRUE(sections) << sections.error().message;
  ASSERT_EQ(sections->size(), 1u);
  const FigureEntry* f = find_figure((*sections)[0], "shift_factors");
  ASSERT_NE(f, nullptr);
  auto laws = read_table(fixture("mastercurve") / "shift_law_curve.csv");
  ASSERT_TRUE(laws) << laws.error().message;
  const Panel& p = f->spec.panels.at(0);
  for (const auto& [series, column] :
       {std::pair<std::string, std::string>{"WLF fit", "log10_aT_wlf"},
        {"Arrhenius fit", "log10_aT_arrhenius"}}) {
    const Series* s = find_series(p, series);
    ASSERT_NE(s, nullptr);
    // The very doubles of the file: nothing is re-evaluated from summary.json parameters.
    EXPECT_EQ(s->x, *laws->numbers("temperature_C")) << series;
    EXPECT_EQ(s->y, *laws->numbers(column)) << series;
  }
  EXPECT_TRUE((*sections)[0].notes.empty());
}

TEST(LoadResults, LeavesOutTheShiftLawsWithANoteWhenShiftLawCurveCsvIsAbsent) {
  const fs::path dir = fixture_copy("mastercurve", {"shift_law_curve.csv"});
  auto sections = load_results({dir});
  ASSERT_TRUE(sections) << sections.error().message;
  const Section& sec = (*sections)[0];
  const FigureEntry* f = find_figure(sec, "shift_factors");
  ASSERT_NE(f, nullptr);
  for (const Series& s : f->spec.panels.at(0).series) {
    EXPECT_EQ(s.name.find("fit"), std::string::npos) << s.name << " drawn without its table";
  }
  ASSERT_EQ(sec.notes.size(), 1u);
  EXPECT_NE(sec.notes[0].find("no shift_law_curve.csv"), std::string::npos) << sec.notes[0];
}

TEST(LoadResults, KeepsEmptyShiftLawCellsAsGapsAndNotesALawWithNoValue) {
  const fs::path dir = fixture_copy("mastercurve", {"shift_law_curve.csv"});
  // WLF undefined at the middle temperature; Arrhenius not fitted at all.
  write_text(dir / "shift_law_curve.csv",
             "temperature_C,log10_aT_wlf,log10_aT_arrhenius\n10,1.5,\n40,,\n70,-2,\n");
  auto sections = load_results({dir});
  ASSERT_TRUE(sections) << sections.error().message;
  const Section& sec = (*sections)[0];
  const FigureEntry* f = find_figure(sec, "shift_factors");
  ASSERT_NE(f, nullptr);
  const Series* wlf = find_series(f->spec.panels.at(0), "WLF fit");
  ASSERT_NE(wlf, nullptr);
  ASSERT_EQ(wlf->y.size(), 3u);
  EXPECT_TRUE(std::isnan(wlf->y[1]));
  for (const Series& s : f->spec.panels.at(0).series) EXPECT_NE(s.name, "Arrhenius fit");
  ASSERT_EQ(sec.notes.size(), 1u);
  EXPECT_NE(sec.notes[0].find("log10_aT_arrhenius column is empty"), std::string::npos)
      << sec.notes[0];
}

TEST(LoadResults, DrawsTheEta0ModelFromModelCurveCsvOrNotesItsAbsence) {
  auto sections = load_results({fixture("eta0")});
  ASSERT_TRUE(sections) << sections.error().message;
  const FigureEntry* f = find_figure((*sections)[0], "eta0");
  ASSERT_NE(f, nullptr);
  auto model = read_table(fixture("eta0") / "model_curve.csv");
  ASSERT_TRUE(model) << model.error().message;
  const Series* s = find_series(f->spec.panels.at(0), "arrhenius fit");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->x, *model->numbers("temperature_C"));
  EXPECT_EQ(s->y, *model->numbers("eta0_model_Pa_s"));
  EXPECT_TRUE((*sections)[0].notes.empty());

  const fs::path dir = fixture_copy("eta0", {"model_curve.csv"});
  auto without = load_results({dir});
  ASSERT_TRUE(without) << without.error().message;
  const Section& sec = (*without)[0];
  ASSERT_EQ(sec.figures.at(0).spec.panels.at(0).series.size(), 1u);  // the plateaus only
  ASSERT_EQ(sec.notes.size(), 1u);
  EXPECT_NE(sec.notes[0].find("no model_curve.csv"), std::string::npos) << sec.notes[0];
}

TEST(LoadResults, NamesTheMissingColumnOfAShiftLawCurveCsv) {
  const fs::path dir = fixture_copy("mastercurve", {"shift_law_curve.csv"});
  write_text(dir / "shift_law_curve.csv", "temperature_C,log10_aT_wlf\n10,1.5\n");
  auto sections = load_results({dir});
  ASSERT_FALSE(sections);
  EXPECT_NE(sections.error().message.find("log10_aT_arrhenius"), std::string::npos)
      << sections.error().message;
  EXPECT_NE(sections.error().message.find("shift_law_curve.csv"), std::string::npos)
      << sections.error().message;
}

TEST(LoadResults, NamesTheMissingFileOfAnIncompleteComparison) {
  const fs::path dir = testing::scratch_dir("report_incomplete");
  fs::copy_file(fixture("comparison") / "comparison.json", dir / "comparison.json");
  fs::copy_file(fixture("comparison") / "comparison.csv", dir / "comparison.csv");
  auto sections = load_results({dir});
  ASSERT_FALSE(sections);
  EXPECT_NE(sections.error().message.find("eta_rev_experiment.csv is missing"), std::string::npos)
      << sections.error().message;
}

TEST(LoadResults, RejectsADirectoryThatIsNotAResultNamingWhatIsMissing) {
  const fs::path dir = testing::scratch_dir("report_not_result");
  auto sections = load_results({dir});
  ASSERT_FALSE(sections);
  EXPECT_NE(
      sections.error().message.find("no summary.json, comparison.json, sweep.json or rates.csv"),
      std::string::npos)
      << sections.error().message;
}

TEST(LoadResults, RejectsAnOlderSchemaVersionNamingIt) {
  const fs::path dir = testing::scratch_dir("report_old_schema");
  write_text(dir / "summary.json", R"({"schema": "shearrev.reversal.v0"})");
  auto sections = load_results({dir});
  ASSERT_FALSE(sections);
  EXPECT_NE(sections.error().message.find("'shearrev.reversal.v0'"), std::string::npos)
      << sections.error().message;
  EXPECT_NE(sections.error().message.find("shearrev.reversal.v1"), std::string::npos);
}

TEST(LoadResults, RejectsAnUnknownSchemaAndASummaryWithoutOne) {
  const fs::path dir = testing::scratch_dir("report_unknown_schema");
  write_text(dir / "summary.json", R"({"schema": "somebody.else.v3"})");
  auto unknown = load_results({dir});
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("unknown"), std::string::npos);
  write_text(dir / "summary.json", R"({"x": 1})");
  auto none = load_results({dir});
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("no \"schema\" key"), std::string::npos);
}

TEST(LoadResults, ReportsInvalidJsonWithItsByteOffset) {
  const fs::path dir = testing::scratch_dir("report_bad_json");
  write_text(dir / "summary.json", "{\"schema\": ");
  auto sections = load_results({dir});
  ASSERT_FALSE(sections);
  EXPECT_NE(sections.error().message.find("byte"), std::string::npos) << sections.error().message;
}

TEST(WriteReport, WritesOneHtmlWithInlineFiguresAndTheFigureFilesBeside) {
  const fs::path dir = testing::scratch_dir("report_write");
  auto summary = write_report({fixture("reversal"), fixture("comparison")}, dir / "report.html");
  ASSERT_TRUE(summary) << summary.error().message;
  EXPECT_EQ(summary->sections, 3u);
  EXPECT_EQ(summary->figures, 4u);
  auto html = read_file_bytes(dir / "report.html");
  ASSERT_TRUE(html);
  EXPECT_NE(html->find("data:image/svg+xml;base64,"), std::string::npos);
  // Self-contained: no external script, stylesheet or image.
  EXPECT_EQ(html->find("src=\"http"), std::string::npos);
  EXPECT_EQ(html->find("<link"), std::string::npos);
  std::size_t svgs = 0, pngs = 0, csvs = 0;
  for (const auto& e : fs::directory_iterator(dir / "report_files")) {
    svgs += e.path().extension() == ".svg";
    pngs += e.path().extension() == ".png";
    csvs += e.path().extension() == ".csv";
  }
  EXPECT_EQ(svgs, 4u);
  EXPECT_EQ(pngs, 4u);
  EXPECT_EQ(csvs, 4u);
  // Nothing temporary is left.
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 2u);
}

TEST(WriteReport, FigureCsvHoldsTheNumbersOfRatesCsv) {
  const fs::path dir = testing::scratch_dir("report_csv");
  auto summary = write_report({fixture("reversal")}, dir / "r.html");
  ASSERT_TRUE(summary) << summary.error().message;
  auto rates = read_table(fixture("reversal") / "rates.csv");
  ASSERT_TRUE(rates);
  fs::path csv;
  for (const auto& e : fs::directory_iterator(dir / "r_files")) {
    if (e.path().filename().string().find("components.csv") != std::string::npos) csv = e.path();
  }
  ASSERT_FALSE(csv.empty());
  auto fig = read_table(csv);
  ASSERT_TRUE(fig) << fig.error().message;
  auto series = fig->text("series");
  auto y = fig->numbers("y");
  auto x = fig->numbers("x");
  auto eta_inf = rates->numbers("eta_inf");
  auto rate = rates->numbers("shear_rate_1_per_s");
  ASSERT_TRUE(series && y && x && eta_inf && rate);
  bool found = false;
  for (std::size_t i = 0; i < series->size(); ++i) {
    if ((*series)[i] != "η_∞ (steady)") continue;
    found = true;
    // Both are printed with 10 significant digits from the same double.
    EXPECT_DOUBLE_EQ((*y)[i], (*eta_inf)[0]);
    EXPECT_DOUBLE_EQ((*x)[i], (*rate)[0]);
  }
  EXPECT_TRUE(found);
}

TEST(WriteReport, WritesNothingWhenOneDirectoryIsBad) {
  const fs::path dir = testing::scratch_dir("report_atomic");
  const fs::path bad = testing::scratch_dir("report_atomic_bad");
  auto summary = write_report({fixture("comparison"), bad}, dir / "report.html");
  ASSERT_FALSE(summary);
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(WriteReport, RejectsAnOutputThatIsNotHtml) {
  const fs::path dir = testing::scratch_dir("report_name");
  auto summary = write_report({fixture("comparison")}, dir / "report.txt");
  ASSERT_FALSE(summary);
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(LoadResults, ShowsASweepDirectoryWithItsFlowCurveByForceTypeAndBothGroupingsOfItsRuns) {
  // tests/fixtures/report/sweep: hand-written after `shearrev sweep` (sweep.json,
  // flowcurve.csv) of two reversal runs in the issue-13 layout (direct = all lubrication as
  // hydrodynamic; by_type_dashpots_as_contact).
  auto sections = load_results({fixture("sweep")});
  ASSERT_TRUE(sections) << sections.error().message;
  ASSERT_EQ(sections->size(), 2u);  // the sweep and the read-off-vs-direct group of its runs
  const Section& sweep = sections->front();
  EXPECT_EQ(sweep.kind, "shearrev.sweep.v1");
  const FigureEntry* flow = find_figure(sweep, "sweep_flow_curve");
  ASSERT_NE(flow, nullptr);
  const Panel& fp = flow->spec.panels.at(0);
  const Series* eta = find_series(fp, "η_{r}");
  const Series* hydro = find_series(fp, "hydrodynamic");
  const Series* contact = find_series(fp, "contact");
  ASSERT_TRUE(eta && hydro && contact);
  EXPECT_DOUBLE_EQ(eta->y[1], 73.0);
  EXPECT_DOUBLE_EQ(eta->y_high[1], 75.0);         // eta_r_stderr 2
  EXPECT_DOUBLE_EQ(hydro->y_low[0], 12.0 - 0.3);  // eta_hydro_stderr
  EXPECT_DOUBLE_EQ(contact->y_high[0], 40.0 + 1.9);
  EXPECT_DOUBLE_EQ(contact->x[1], 11.61831085);  // against reduced stress
  const Section& group = sections->back();
  EXPECT_EQ(group.kind, "simulation read-off vs direct");
  const Panel& p = group.figures.at(0).spec.panels.at(0);
  ASSERT_EQ(p.series.size(), 6u);
  const Series* lub = find_series(p, "hydro after: all lubrication (default)");
  const Series* dash = find_series(p, "hydro after: dashpots as contact");
  const Series* springs = find_series(p, "contact before: springs (default)");
  const Series* both = find_series(p, "contact before: springs + dashpots");
  ASSERT_TRUE(lub && dash && springs && both);
  EXPECT_EQ(lub->x, (std::vector<double>{0.3, 3.0}));
  EXPECT_DOUBLE_EQ(lub->y[0], 28.0);
  EXPECT_DOUBLE_EQ(dash->y[0], 28.0 - 6.0);  // less the dashpots after the reversal
  EXPECT_DOUBLE_EQ(springs->y[1], 60.0);
  EXPECT_DOUBLE_EQ(both->y[1], 60.0 + 3.5);  // plus the dashpots before it
}

TEST(LoadResults, NamesTheMissingFlowCurveOfASweepDirectory) {
  const fs::path dir = testing::scratch_dir("report_sweep_missing") / "sweep";
  fs::create_directories(dir);
  fs::copy_file(fixture("sweep") / "sweep.json", dir / "sweep.json");
  auto sections = load_results({dir});
  ASSERT_FALSE(sections);
  EXPECT_NE(sections.error().message.find("flowcurve.csv"), std::string::npos)
      << sections.error().message;
  EXPECT_NE(sections.error().message.find(dir.string()), std::string::npos);
}

}  // namespace
}  // namespace shearrev::report
