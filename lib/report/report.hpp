#pragma once
/// `shearrev report`: one self-contained HTML file showing shearrev result directories, each
/// with its figures, a table of its numbers with uncertainties, its warnings and provenance.
///
/// Result directories are recognised by their files (they are only read, never changed):
///   - a reversal run's top directory: rates.csv (one row per input), with the per-input
///     directories DIR/<stem>/ beside it (shown too);
///   - a per-input reversal directory: summary.json of schema shearrev.reversal.v1, eta_rev.csv
///     and (optional) calibrated.h5 with its `masked` channel;
///   - shearrev.mastercurve.v1 (shifts.csv; optional master_curve.csv and shift_law_curve.csv,
///     the tabulated WLF/Arrhenius laws), shearrev.eta0.v1 (eta0.csv; optional model_curve.csv,
///     the tabulated eta0(T) model), shearrev.onset.v1 (onset.csv; optional fit_curve.csv and
///     model_curve.csv), shearrev.simulation.v1 (summary.json, optional samples.csv). Fitted
///     lines are drawn only from these tables, never evaluated here; an absent optional table
///     leaves its figure or line out with a note naming the file;
///   - a comparison directory: comparison.json of schema shearrev.comparison.v1 with
///     comparison.csv, eta_rev_experiment.csv and eta_rev_simulation.csv;
///   - a sweep directory: sweep.json of schema shearrev.sweep.v1 with flowcurve.csv (its flow
///     curve by force type with the block-averaged standard errors, one colour per curve), and
///     the runs' summary.json under runs/ (their reversals join the read-off-vs-direct figure).
/// Anything else is an Error naming the directory and the missing file; a summary.json whose
/// schema is older or unknown is an Error naming the schema found and the ones this version
/// reads. Every directory is loaded and checked before anything is drawn or written.
///
/// Outputs: OUT.html, and beside it OUT_files/ (for report.html: report_files/) with every
/// figure as SVG, PNG and the CSV of its data (figure.hpp), so a figure can go into a paper.
/// The figures are inline in the HTML as SVG data: URIs (no network, no external file). The
/// HTML carries a tiny script that, on load, checks every figure decoded (img.complete and
/// naturalWidth > 0) and writes the verdict into <div id="figure-check" data-status="ok|failed">.
/// Written atomically: the figures go into a temporary directory, the HTML is assembled in
/// memory, then the directory is renamed into place and the HTML written (temporary + rename);
/// on any error nothing is left behind.
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"
#include "report/figure.hpp"

namespace shearrev::report {

/// A table of numbers (already formatted, uncertainties as "value ± stderr").
struct TableView {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

struct FigureEntry {
  std::string name;     ///< short name, part of the file stem ("eta_rev", "components" ...)
  std::string caption;  ///< one sentence under the figure in the HTML
  FigureSpec spec;
};

/// What the report shows for one result directory (or one group of them).
struct Section {
  std::string title;
  std::string kind;  ///< the schema, or "reversal rates" for a top reversal directory
  std::filesystem::path dir;
  std::vector<FigureEntry> figures;
  std::vector<TableView> tables;
  std::vector<std::string> warnings;  ///< the result's own warnings
  std::vector<std::string> notes;     ///< what the report could not show, and why
  /// Inputs with their SHA-256 (path, hash); hash "" when the result does not record one.
  std::vector<std::pair<std::string, std::string>> inputs;
  nlohmann::json provenance;  ///< profile, options, version ... as the result records them
};

/// Loads every directory into sections (a top reversal directory gives its own section plus one
/// per input directory; simulation directories, and the runs of sweep directories, with
/// reversals also give one read-off-vs-direct section across them: the seed's Fig. 3(c), both
/// by-type groupings of the direct split). Errors as described at the top of this file.
[[nodiscard]] Expected<std::vector<Section>> load_results(
    const std::vector<std::filesystem::path>& dirs);

struct ReportOptions {
  std::string title = "shearrev report";  ///< the HTML title and first heading; non-empty
  int figure_width_px = 900;              ///< every figure's size [px]; 200..4000
  int figure_height_px = 600;             ///< [px]; 150..4000

  [[nodiscard]] Status validate() const;
};

struct ReportSummary {
  std::filesystem::path html;       ///< the report written
  std::filesystem::path files_dir;  ///< the figures' directory beside it
  std::size_t sections = 0;
  std::size_t figures = 0;
  std::vector<std::string> notes;  ///< every section's notes, prefixed by its title
};

/// The HTML of a report whose figures were written to `figure_files` (same order as the
/// sections' figures; each file's SVG is inlined). `files_dir_name` is the relative name of the
/// figures' directory, for links. Error when a figure's SVG cannot be read.
[[nodiscard]] Expected<std::string> render_html(const std::vector<Section>& sections,
                                                const std::vector<FigureFiles>& figure_files,
                                                const std::string& files_dir_name,
                                                const ReportOptions& options);

/// Loads `dirs`, draws every figure and writes OUT and OUT's _files directory (see above).
[[nodiscard]] Expected<ReportSummary> write_report(const std::vector<std::filesystem::path>& dirs,
                                                   const std::filesystem::path& out,
                                                   const ReportOptions& options = {});

// --- helpers of the section loaders and the page (sections, flow_sections, report.cpp) ---
/// "1.234 ± 0.012": the value to the precision of its standard error (2 significant digits of
/// the error); "1.234" when the error is not finite; "–" when the value is not finite.
[[nodiscard]] std::string format_uncertain(double value, double stderr_value);
/// A number with 4 significant digits, "–" when not finite.
[[nodiscard]] std::string format_number(double value);
/// Base64 (RFC 4648) of bytes, for data: URIs.
[[nodiscard]] std::string base64(std::string_view bytes);
/// Text escaped for HTML element content and attribute values.
[[nodiscard]] std::string html_escape(std::string_view text);

}  // namespace shearrev::report
