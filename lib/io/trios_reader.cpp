// TA Instruments TRIOS "Export to LIMS" text reader.
//
// Layout (tab-separated, UTF-8 or Windows-1252, CRLF or LF):
//   [Section] or [Section: Sub] headers, each followed by `key<TAB>value` lines;
//   one [Step] section per measurement step:
//     Step name<TAB>Frequency sweep (150.0 °C)
//     Number of points<TAB>17
//     Variables<TAB>name 1<TAB>name 2 ...
//     Units<TAB>unit 1<TAB>unit 2 ...
//     Data point<TAB>v1<TAB>v2 ...        (one line per point; the first cell is a label)
// File-level sections become dataset properties `<Section>/<key>`; the lines of a step before
// its Variables row become block properties. One Block per step, named by its `Step name`
// (made unique; "step <k>" when the step has none). A step whose data rows fall short of its
// `Number of points` is reported as truncated. Numeric columns are converted to SI
// (vendor_table.hpp); status-bit, transducer and date columns are text columns.
#include <optional>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "io/text_common.hpp"
#include "io/vendor_table.hpp"

namespace shearrev::io {
namespace {
using detail::trim;

bool is_section_header(std::string_view line, std::string_view& name) {
  const std::string_view t = trim(line);
  if (t.size() < 2 || t.front() != '[' || t.back() != ']') return false;
  name = trim(t.substr(1, t.size() - 2));
  return true;
}

struct PendingStep {
  Block block;
  std::size_t section_line = 0;
  std::optional<detail::VendorTable> table;
  std::optional<double> expected_points;
  std::size_t expected_points_line = 0;
};

std::vector<std::string> tail_fields(const std::vector<std::string_view>& fields) {
  std::vector<std::string> out;
  for (std::size_t k = 1; k < fields.size(); ++k) out.emplace_back(trim(fields[k]));
  while (!out.empty() && out.back().empty()) out.pop_back();  // trailing tabs
  return out;
}

}  // namespace

Expected<Dataset> parse_trios(std::string_view bytes, std::string_view file_name,
                              const ReadOptions& options) {
  std::string storage;
  std::string_view text;
  const detail::TextEncoding encoding = detail::decode_to_utf8(bytes, storage, text);
  Dataset dataset;
  dataset.format = "trios";
  dataset.path = std::string(file_name);
  dataset.properties.set("encoding", std::string(detail::encoding_name(encoding)));

  std::vector<PendingStep> steps;
  std::string section;
  bool in_step = false;
  bool any_section = false;
  detail::LineReader lines(text);
  std::string_view line;
  while (lines.next(line)) {
    const std::size_t at = lines.line_number();
    std::string_view name;
    if (is_section_header(line, name)) {
      any_section = true;
      section = std::string(name);
      in_step = detail::iequals(name, "step");
      if (in_step) {
        steps.emplace_back();
        steps.back().section_line = at;
      }
      continue;
    }
    if (detail::is_blank(line, '\t')) continue;
    if (!any_section) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: '{}' before any [Section] header; expected a TRIOS LIMS export "
                        "starting with a line such as '[Version]'",
                        file_name, at, detail::printable(line));
    }
    const std::vector<std::string_view> fields = detail::split_views(line, '\t');
    const std::string key(trim(fields[0]));
    if (!in_step) {
      const std::size_t tab = line.find('\t');
      const std::string_view value =
          tab == std::string_view::npos ? "" : trim(line.substr(tab + 1));
      if (!key.empty()) {
        SHEARREV_RETURN_IF_ERROR(detail::set_property(dataset.properties, section + "/" + key,
                                                      std::string(value), file_name, at));
      }
      continue;
    }
    PendingStep& step = steps.back();
    if (step.table) {
      SHEARREV_RETURN_IF_ERROR(
          step.table->add_row(std::vector<std::string_view>(fields.begin() + 1, fields.end()), at));
      continue;
    }
    if (detail::iequals(key, "Variables")) {
      std::vector<std::string> names = tail_fields(fields);
      if (names.empty()) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: empty 'Variables' row; expected tab-separated column names",
                          file_name, at);
      }
      std::vector<std::string> units;
      detail::LineReader look = lines;
      std::string_view units_line;
      if (look.next(units_line)) {
        const auto unit_fields = detail::split_views(units_line, '\t');
        if (detail::iequals(trim(unit_fields[0]), "Units")) {
          for (std::size_t k = 1; k < unit_fields.size() && k <= names.size(); ++k) {
            units.emplace_back(trim(unit_fields[k]));
          }
          lines = look;
        }
      }
      step.table.emplace(file_name, std::move(names), std::move(units), at);
      continue;
    }
    const std::size_t tab = line.find('\t');
    const std::string value(tab == std::string_view::npos ? "" : trim(line.substr(tab + 1)));
    if (detail::iequals(key, "Step name")) {
      step.block.name = value;
    } else if (detail::iequals(key, "Number of points")) {
      double n = 0.0;
      if (detail::parse_number(value, false, n) != detail::NumberStatus::kOk || n < 0 ||
          n != static_cast<double>(static_cast<long long>(n))) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: 'Number of points' is '{}'; expected a whole number >= 0",
                          file_name, at, detail::printable(value));
      }
      step.expected_points = n;
      step.expected_points_line = at;
    }
    if (!key.empty()) {
      SHEARREV_RETURN_IF_ERROR(
          detail::set_property(step.block.properties, key, value, file_name, at));
    }
  }
  if (!any_section) {
    return make_error(ErrorCode::kParse,
                      "{}:1: empty file; expected a TRIOS LIMS export with [Section] headers",
                      file_name);
  }
  if (steps.empty()) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: no [Step] section; expected at least one step with a Variables row, "
                      "a Units row and data points",
                      file_name, lines.line_number());
  }
  std::vector<std::string> names;
  for (std::size_t k = 0; k < steps.size(); ++k) {
    PendingStep& step = steps[k];
    if (!step.table) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: step '{}' (line {}) has no 'Variables' row; expected a Variables "
                        "row, a Units row and data points (file truncated?)",
                        file_name, lines.line_number(), step.block.name, step.section_line);
    }
    if (step.expected_points && static_cast<double>(step.table->rows()) != *step.expected_points) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: step '{}' has {} data points but line {} announces {}; expected "
                        "every announced point (file truncated?)",
                        file_name, lines.line_number(), step.block.name, step.table->rows(),
                        step.expected_points_line, *step.expected_points);
    }
    if (step.block.name.empty()) {
      step.block.name = "step " + std::to_string(k + 1);
      step.block.properties.set("name_generated",
                                "the export gives this step no 'Step name'; named by position");
    }
    names.push_back(step.block.name);
  }
  detail::make_unique_names(names);
  for (std::size_t k = 0; k < steps.size(); ++k) {
    PendingStep& step = steps[k];
    step.block.name = names[k];
    step.block.properties.set("step_index", std::to_string(k + 1));
    // The step's own clock first (points of a step are timed from its start), then the
    // file's; TRIOS also writes "Run time" (since the instrument's run began).
    static constexpr std::string_view kTimeColumns[] = {"Step time", "Time", "Run time"};
    step.table->finish(step.block, options, kTimeColumns);
    dataset.blocks.push_back(std::move(step.block));
  }
  return dataset;
}

Expected<Dataset> read_trios(const std::filesystem::path& path, const ReadOptions& options) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_trios(bytes, path.string(), options);
}

}  // namespace shearrev::io
