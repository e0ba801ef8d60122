// The CSV files of `eta0`, `mastercurve`, `onset` (lib/results/flow_tables) and `sweep`'s
// flowcurve.csv (lib/results/sweep_flow_curve): every file kind written and read back to the
// same rows, the header the one column list gives, and one-line errors naming the file, the
// line and the column.
#include "results/flow_tables.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "results/sweep_flow_curve.hpp"
#include "test_paths.hpp"

namespace shearrev::results {
namespace {

namespace fs = std::filesystem;

class FlowTables : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::scratch_dir("flow_tables"); }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const char* file, const std::string& text) {
    ASSERT_TRUE(write_file_atomic(dir_ / file, text));
  }
  fs::path dir_;
};

TEST_F(FlowTables, Eta0CsvAndItsModelCurveReadBackToTheRowsWritten) {
  const std::vector<Eta0Row> rows = {{15.0, 0.1967522154, 4.004364197e-4, 10},
                                     {25.0, 0.12, 1e-3, 11}};
  write(kEta0CsvFile, to_csv(rows));
  EXPECT_EQ(to_csv(rows).substr(0, to_csv(rows).find('\n')),
            "temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points");
  auto back = read_eta0_table(dir_);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, rows);

  const std::vector<Eta0ModelRow> model = {{15.0, 0.2}, {15.3, 0.19}};
  write(kModelCurveCsvFile, to_csv(model));
  auto model_back = read_eta0_model_curve(dir_);
  ASSERT_TRUE(model_back) << model_back.error().message;
  EXPECT_EQ(*model_back, model);
}

TEST_F(FlowTables, MastercurveFilesReadBackToTheRowsWrittenInBothLayouts) {
  const std::vector<ShiftRow> shifts = {{10.0, 1.5, 0.02, 0.0, 0.0}, {30.0, 0.0, 0.0, 0.1, 0.01}};
  write(kShiftsCsvFile, to_csv(shifts));
  auto s = read_shifts(dir_);
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(*s, shifts);

  const std::vector<FreeMasterCurveRow> free = {{10.0, 0.1, 2e5, 1e5, 3.9, 2e5, 1e5},
                                                {30.0, 1.0, 3e5, 2e5, 1.0, 3e5, 2e5}};
  write(kMasterCurveCsvFile, to_csv(free));
  auto f = read_master_curve_points(dir_);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_FALSE(f->physics);
  EXPECT_EQ(f->free, free);
  const MasterCurveAxes axes = master_curve_axes(*f);
  EXPECT_EQ(axes.x.name, "x");
  EXPECT_EQ(axes.y_reduced.name, "y_reduced");
  EXPECT_EQ(axes.x_reduced.values, (std::vector<double>{3.9, 1.0}));

  const std::vector<PhysicsMasterCurveRow> physics = {{20.0, 1.0, 10.0, 0.1, 2.0, 9.0, 0},
                                                      {20.0, 2.0, 12.0, 0.2, 4.0, 11.0, 0}};
  write(kMasterCurveCsvFile, to_csv(physics));
  auto p = read_master_curve_points(dir_);
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_TRUE(p->physics);
  EXPECT_EQ(p->relative, physics);
  EXPECT_EQ(master_curve_axes(*p).x.name, "stress_Pa");

  const std::vector<ShiftLawRow> laws = {{10.0, 1.6, 1.3}, {40.0, -0.5, -0.4}};
  write(kShiftLawCsvFile, to_csv(laws));
  auto l = read_shift_laws(dir_);
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_EQ(*l, laws);
}

TEST_F(FlowTables, OnsetFilesReadBackWithAndWithoutTheSimulationColumns) {
  std::vector<OnsetRow> rows = {{20.0, 9.7, 0.35, 1.26, 0.33, 5.0, 0.5, 2e-9, 2e-10},
                                {40.0, 8.0, 0.3, 1.1, 0.2, 6.0, 0.6, 3e-9, 3e-10}};
  write(kOnsetCsvFile, to_csv(rows, /*with_simulation=*/true));
  auto with = read_onset_table(dir_);
  ASSERT_TRUE(with) << with.error().message;
  EXPECT_EQ(*with, rows);

  write(kOnsetCsvFile, to_csv(rows, /*with_simulation=*/false));
  auto without = read_onset_table(dir_);
  ASSERT_TRUE(without) << without.error().message;
  ASSERT_EQ(without->size(), 2u);
  EXPECT_EQ((*without)[1].onset_stress_Pa_stderr, 0.2);
  EXPECT_TRUE(std::isnan((*without)[1].sigma0_Pa));

  const std::vector<OnsetFitRow> fit = {{20.0, 0.1, 21.08, 0.2, 21.07, 5.9e-4, 0},
                                        {20.0, 0.2, 22.0, 0.3, 21.9, 1e-3, 4}};
  write(kFitCurveCsvFile, to_csv(fit));
  auto fit_back = read_onset_fit_curve(dir_);
  ASSERT_TRUE(fit_back) << fit_back.error().message;
  EXPECT_EQ(*fit_back, fit);

  const std::vector<OnsetModelRow> model = {{20.0, 0.1, 21.07}, {40.0, 0.1, 15.0}};
  write(kModelCurveCsvFile, to_csv(model));
  auto model_back = read_onset_model_curve(dir_);
  ASSERT_TRUE(model_back) << model_back.error().message;
  EXPECT_EQ(*model_back, model);
}

TEST_F(FlowTables, WritesANumberThatIsNotFiniteAsAnEmptyCellAndReadsItBackAsNaN) {
  const std::vector<ShiftLawRow> laws = {{10.0, std::nan(""), 1.3}};
  EXPECT_EQ(to_csv(laws), "temperature_C,log10_aT_wlf,log10_aT_arrhenius\n10,,1.3\n");
  write(kShiftLawCsvFile, to_csv(laws));
  auto l = read_shift_laws(dir_);
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_TRUE(std::isnan((*l)[0].log10_aT_wlf));
}

TEST_F(FlowTables, NamesTheFileTheLineAndTheColumnOfABadCell) {
  write(kEta0CsvFile,
        "temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points\n15,0.2,0.01,10\n"
        "25,abc,0.01,10\n");
  auto bad = read_eta0_table(dir_);
  ASSERT_FALSE(bad);
  const std::string& m = bad.error().message;
  EXPECT_NE(m.find((dir_ / kEta0CsvFile).string() + ":3"), std::string::npos) << m;
  EXPECT_NE(m.find("eta0_Pa_s"), std::string::npos) << m;
  EXPECT_NE(m.find("expected a number"), std::string::npos) << m;

  write(kEta0CsvFile, "temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points\n15,0.2,0.01,1.5\n");
  auto fraction = read_eta0_table(dir_);
  ASSERT_FALSE(fraction);
  EXPECT_NE(fraction.error().message.find("whole number"), std::string::npos)
      << fraction.error().message;

  write(kShiftsCsvFile, "temperature_C,log10_aT\n10,1\n");
  auto missing = read_shifts(dir_);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("no column 'log10_aT_stderr'"), std::string::npos)
      << missing.error().message;
}

TEST_F(FlowTables, SweepFlowCurveReadsTheSweptKeysAndTheSteadyColumns) {
  write(kSweepFlowCurveFile,
        "phi,shear_rate,shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,"
        "eta_contact,eta_repulsion\n0.55,0.3,0.3,0.8,52,2,12,40,0\n");
  auto rows = read_sweep_flow_curve(dir_);
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_EQ(rows->size(), 1u);
  const SweepFlowCurveRow& r = rows->front();
  ASSERT_EQ(r.keys.size(), 2u);
  EXPECT_EQ(sweep_curve_name(r), "phi=0.55");
  EXPECT_EQ(r.steady.eta_r, 52.0);
  EXPECT_EQ(r.steady.stress_reduced, 0.8);
  EXPECT_TRUE(std::isnan(r.steady.eta_hydro_stderr));  // a column of later versions
}

}  // namespace
}  // namespace shearrev::results
