#pragma once
/// DIR/<stem>/eta_rev.csv of `shearrev reversal` (a contract: the columns keep their names):
///
///   strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals
///
/// eta_rev(gamma) averaged over reversals, one row per non-empty log-strain bin, the bins of
/// rate sign +1 first: strain = bin centre [-], rate_sign = +1 / -1 (the rate after the
/// reversal), eta_rev and its standard error relative to eta0 [-] (empty when not finite),
/// count = samples in the bin, n_reversals = reversals with a sample in it. The typed curve is
/// reversal::ReversalCurve (the bin edges are not in the file: read back as NaN).
///
/// `shearrev compare` writes the matched curves of both sides as
///   strain,rate_sign,eta_rev,eta_rev_stderr,shear_rate_1_per_s
/// (eta_rev_experiment.csv, eta_rev_simulation.csv), one block per matched rate.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::results {

/// The typed curve of one rate sign (bins in increasing strain).
using EtaRevCurve = reversal::ReversalCurve;

/// eta_rev.csv of one analysed input.
[[nodiscard]] std::string reversal_curve_csv(const reversal::ReversalResult& result);

/// Parses eta_rev.csv bytes (`file_name` names it in errors): the curves in file order, one per
/// rate sign. Errors name the file, the line and the column; a rate_sign other than +1 / -1 and
/// a count that is not a whole number >= 0 are errors. Never throws, whatever the bytes.
[[nodiscard]] Expected<std::vector<reversal::ReversalCurve>> parse_eta_rev_curve(
    std::string_view bytes, std::string_view file_name);
/// Reads and parses an eta_rev.csv file; errors name the file.
[[nodiscard]] Expected<std::vector<reversal::ReversalCurve>> read_eta_rev_curve(
    const std::filesystem::path& file);

/// The header of compare's eta_rev_experiment.csv / eta_rev_simulation.csv.
[[nodiscard]] std::string matched_curves_header();
/// The rows of `curves` with a fifth column, the experimental rate [1/s] they were matched at.
[[nodiscard]] std::string matched_curve_rows(const std::vector<reversal::ReversalCurve>& curves,
                                             double shear_rate_1_per_s);
/// Reads compare's eta_rev_experiment.csv / eta_rev_simulation.csv back: one curve per run of
/// rows with the same rate sign (the files hold no counts: count and n_reversals read as 0).
[[nodiscard]] Expected<std::vector<reversal::ReversalCurve>> read_matched_curves(
    const std::filesystem::path& file);

}  // namespace shearrev::results
