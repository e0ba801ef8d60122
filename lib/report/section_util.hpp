#pragma once
/// Internals shared by the section loaders of lib/report (sections.cpp, flow_sections.cpp):
/// JSON access that never throws, and the figure building blocks every loader uses.
/// Not part of the public API.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "report/report.hpp"
#include "results/eta0_fit.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/master_curve.hpp"
#include "results/onset_fit.hpp"

namespace shearrev::report::detail {

/// Reads and parses a JSON file; errors name the file (and the byte of a syntax error).
[[nodiscard]] Expected<nlohmann::json> read_json(const std::filesystem::path& path);

/// j[key] as a number; NaN when absent, null or not a number.
[[nodiscard]] double num(const nlohmann::json& j, std::string_view key);
/// j[key] as text; "" when absent or not a string.
[[nodiscard]] std::string str(const nlohmann::json& j, std::string_view key);
/// j[key] when it is an object, else an empty object.
[[nodiscard]] const nlohmann::json& obj(const nlohmann::json& j, std::string_view key);
/// j[key] as a list of strings (non-strings dumped as JSON); empty when absent.
[[nodiscard]] std::vector<std::string> strings(const nlohmann::json& j, std::string_view key);
/// A required file of a result directory; the error names the directory, the kind of result
/// and the missing file.
[[nodiscard]] Status require_file(const std::filesystem::path& dir, const std::string& file,
                                  const std::string& kind);

/// value ± err as y, y - err, y + err vectors (for error bars and bands).
struct WithErrors {
  std::vector<double> y, low, high;
};
[[nodiscard]] WithErrors with_errors(const std::vector<double>& y, const std::vector<double>& err);

/// A series with error bars or a band.
[[nodiscard]] Series series_with_errors(std::string name, std::vector<double> x,
                                        const std::vector<double>& y,
                                        const std::vector<double>& err, SeriesStyle style,
                                        ErrorStyle errors, int color = -1);

/// The eta_rev(gamma) curves (read by lib/results from eta_rev.csv or compare's matched-curve
/// files) as one banded series per rate sign, named `prefix` plus the sign; `path` names the
/// file in the error when no curve has rate sign +1 or -1.
[[nodiscard]] Expected<std::vector<Series>> eta_rev_series(
    const std::vector<results::EtaRevCurve>& curves, const std::string& path,
    const std::string& prefix, int first_color, bool dashed);

/// The section kinds dispatched by load_results.
[[nodiscard]] Expected<Section> load_mastercurve(const std::filesystem::path& dir,
                                                 const results::MasterCurveSummary& summary);
[[nodiscard]] Expected<Section> load_eta0(const std::filesystem::path& dir,
                                          const results::Eta0Summary& summary);
[[nodiscard]] Expected<Section> load_onset(const std::filesystem::path& dir,
                                           const results::OnsetSummary& summary);

}  // namespace shearrev::report::detail
