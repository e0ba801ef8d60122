#include "results/eta_rev_curve.hpp"

#include <fmt/format.h>

#include <limits>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"  // printable_name: cells may hold line ends
#include "results/format.hpp"
#include "results/table.hpp"

namespace shearrev::results {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The curves of a table with strain, rate_sign, eta_rev, eta_rev_stderr and, when `counts`,
// count and n_reversals columns.
Expected<std::vector<reversal::ReversalCurve>> curves_of(const Table& t, bool counts) {
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<double> strain, t.numbers("strain"));
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<double> sign, t.numbers("rate_sign"));
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<double> eta, t.numbers("eta_rev"));
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<double> err, t.numbers("eta_rev_stderr"));
  std::vector<std::size_t> count(t.rows.size(), 0), n_rev(t.rows.size(), 0);
  if (counts) {
    SHEARREV_ASSIGN_OR_RETURN(count, t.counts("count"));
    SHEARREV_ASSIGN_OR_RETURN(n_rev, t.counts("n_reversals"));
  }
  std::vector<reversal::ReversalCurve> curves;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    if (sign[i] != 1.0 && sign[i] != -1.0) {
      return make_error(ErrorCode::kParse, "{}:{}: column 'rate_sign' holds '{}'; expected 1 or -1",
                        t.path, t.row_lines[i],
                        printable_name(t.rows[i][*t.column_index("rate_sign")]));
    }
    const int s = sign[i] > 0.0 ? 1 : -1;
    if (curves.empty() || curves.back().rate_sign != s) {
      curves.push_back(reversal::ReversalCurve{.rate_sign = s, .bins = {}});
    }
    reversal::CurveBin b;
    b.strain = strain[i];
    b.strain_low = kNaN;
    b.strain_high = kNaN;
    b.mean = eta[i];
    b.standard_error = err[i];
    b.count = count[i];
    b.n_reversals = n_rev[i];
    curves.back().bins.push_back(b);
  }
  return curves;
}

}  // namespace

std::string reversal_curve_csv(const reversal::ReversalResult& r) {
  std::string out = "strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals\n";
  for (const auto& curve : r.curves) {
    for (const auto& b : curve.bins) {
      out += fmt::format("{},{},{},{},{},{}\n", csv_cell(b.strain), curve.rate_sign,
                         csv_cell(b.mean), csv_cell(b.standard_error), b.count, b.n_reversals);
    }
  }
  return out;
}

Expected<std::vector<reversal::ReversalCurve>> parse_eta_rev_curve(std::string_view bytes,
                                                                   std::string_view file_name) {
  SHEARREV_ASSIGN_OR_RETURN(const Table t, parse_table(bytes, std::string(file_name)));
  return curves_of(t, true);
}

Expected<std::vector<reversal::ReversalCurve>> read_matched_curves(
    const std::filesystem::path& file) {
  SHEARREV_ASSIGN_OR_RETURN(const Table t, read_table(file));
  return curves_of(t, false);
}

Expected<std::vector<reversal::ReversalCurve>> read_eta_rev_curve(
    const std::filesystem::path& file) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(file));
  return parse_eta_rev_curve(bytes, file.string());
}

std::string matched_curves_header() {
  return "strain,rate_sign,eta_rev,eta_rev_stderr,shear_rate_1_per_s\n";
}

std::string matched_curve_rows(const std::vector<reversal::ReversalCurve>& curves,
                               double shear_rate_1_per_s) {
  std::string out;
  const std::string rate = csv_cell(shear_rate_1_per_s);
  for (const auto& curve : curves) {
    for (const auto& b : curve.bins) {
      out += fmt::format("{},{},{},{},{}\n", csv_cell(b.strain), curve.rate_sign, csv_cell(b.mean),
                         csv_cell(b.standard_error), rate);
    }
  }
  return out;
}

}  // namespace shearrev::results
