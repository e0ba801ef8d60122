#pragma once
/// DIR/rates.csv of `shearrev reversal` (a contract: the columns keep their names and order;
/// additions go at the end):
///
///   input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,
///   eta_H,eta_H_stderr,eta_C,eta_C_stderr
///
/// One row per analysed input and rate group. `input` is the analysed file as given (RFC 4180
/// quoted when it holds a comma or a quote); `temperature_C` [degC] may be empty; `eta0_Pa_s`
/// [Pa s]; `shear_rate_1_per_s` [1/s]; `eta_*` relative viscosities [-] (eta / eta0) with their
/// standard errors; an empty cell is a value that is not finite (or an error that cannot be
/// given). The typed table is flow::ReversalRatesTable, the flow-curve source built from it.
/// This header is the one writer and the one reader of the file (the report, `compare`,
/// `mastercurve` and `onset` all read it through read_rates_table / parse_rates_table).
#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "flow/rates_source.hpp"
#include "results/reversal_run.hpp"

namespace shearrev::results {

/// The typed table and its rows (the flow-curve source types, under the names of this file).
using RatesTable = flow::ReversalRatesTable;
using RatesRow = flow::ReversalRate;

/// The columns, in the order written.
inline constexpr std::array<std::string_view, 11> kRatesTableColumns = {
    "input",        "temperature_C", "eta0_Pa_s",      "shear_rate_1_per_s",
    "n_reversals",  "eta_inf",       "eta_inf_stderr", "eta_H",
    "eta_H_stderr", "eta_C",         "eta_C_stderr"};

/// rates.csv of several inputs: one row per input and rate group (ReversalResult::by_rate).
[[nodiscard]] std::string rates_csv(const std::vector<const ReversalRun*>& runs);

/// Parses rates.csv bytes (`file_name` names it in errors). The header must hold every column
/// above (any order; extra columns ignored). Errors name the file, the line and the column
/// ("rates.csv:3: column 'eta_inf': 'abc' is not a number") and list the columns a missing one
/// was looked for in. Never throws, whatever the bytes.
[[nodiscard]] Expected<flow::ReversalRatesTable> parse_rates_table(std::string_view bytes,
                                                                   std::string_view file_name);
/// Reads and parses a rates.csv file; errors name the file.
[[nodiscard]] Expected<flow::ReversalRatesTable> read_rates_table(
    const std::filesystem::path& file);

/// True when the first line of `bytes` is a rates.csv header (starts with "input," and has the
/// eta_inf and shear_rate_1_per_s columns): tells reversal results from flow-curve files.
[[nodiscard]] bool looks_like_rates_table(std::string_view bytes);

}  // namespace shearrev::results
