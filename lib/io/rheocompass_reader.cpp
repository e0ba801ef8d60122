// Anton Paar RheoCompass text export reader.
//
// Layout (tab-separated; Windows-1252, UTF-8 or UTF-16LE with BOM; CRLF or LF):
//   Project:<TAB>"name"                      -> dataset property `Project`
//   Test:<TAB>Steady State Viscosity Curve-LO80C   -> a new test (Block)
//   Result:<TAB>Viscosity curve 1             -> block property `Result`
//   Interval and data points:<TAB>1<TAB>25    -> block properties; 25 = points announced
//   Interval data:<TAB>Point No.<TAB>Time<TAB>Shear Rate ...   -> column names (from cell 1)
//   <TAB><TAB>Constant component ...          -> sub-header rows (channel property `subheader`)
//   <TAB><TAB>[s]<TAB>[1/s]<TAB>[Pa] ...      -> the units row (bracketed cells)
//   (rows holding only tabs or blanks before the first data row are skipped, any number)
//   <TAB>1<TAB>10<TAB>0.01 ...                -> data rows (first cell empty)
//   a blank line or the next `Key:` line ends the table.
// One Block per test, named by its Test: line; a test with an empty name is called "test <k>"
// (k = its 1-based position) and gets the block property `name_generated`. A second
// `Interval data:` table inside one test becomes its own block "<test> (interval <k>)".
// Status columns ("Dy_auto") are text columns (vendor_table.hpp); units are converted to SI.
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

std::string unquote(std::string_view s) {
  s = trim(s);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return std::string(trim(s));
}

bool is_units_row(const std::vector<std::string_view>& fields) {
  bool any = false;
  for (std::size_t k = 1; k < fields.size(); ++k) {
    const std::string_view f = trim(fields[k]);
    if (f.empty()) continue;
    if (f.size() < 2 || f.front() != '[' || f.back() != ']') return false;
    any = true;
  }
  return any;
}

struct Table {
  std::vector<std::string> names;
  std::optional<detail::VendorTable> rows;
  std::vector<std::string> subheaders;  ///< per column, joined sub-header cells
  std::optional<double> expected_points;
  std::size_t header_line = 0;
  bool units_seen = false;
};

struct Test {
  std::string name;
  Properties properties;
  std::size_t line = 0;
  std::vector<Table> tables;
};

}  // namespace

Expected<Dataset> parse_rheocompass(std::string_view bytes, std::string_view file_name,
                                    const ReadOptions& options) {
  std::string storage;
  std::string_view text;
  const detail::TextEncoding encoding = detail::decode_to_utf8(bytes, storage, text);
  Dataset dataset;
  dataset.format = "rheocompass";
  dataset.path = std::string(file_name);
  dataset.properties.set("encoding", std::string(detail::encoding_name(encoding)));

  std::vector<Test> tests;
  std::optional<double> announced;  // from the last "Interval and data points:" line
  detail::LineReader lines(text);
  std::string_view line;
  bool in_table = false;  // between "Interval data:" and the end of its rows
  while (lines.next(line)) {
    const std::size_t at = lines.line_number();
    const std::vector<std::string_view> fields = detail::split_views(line, '\t');
    const std::string_view first = trim(fields[0]);
    if (detail::is_blank(line, '\t')) {
      // Rows of separators (or blanks) between the names row and the first data row (some
      // exports put a tabs-only row before the units row) do not end the table.
      if (in_table && tests.back().tables.back().rows->rows() == 0) continue;
      in_table = false;
      continue;
    }
    if (in_table && first.empty()) {
      Table& table = tests.back().tables.back();
      const std::vector<std::string_view> cells(fields.begin() + 1, fields.end());
      if (table.rows->rows() == 0 && !table.units_seen) {
        bool numeric = false;
        for (const auto& c : cells) {
          double v = 0.0;
          numeric = numeric || detail::parse_number(c, false, v) == detail::NumberStatus::kOk;
        }
        if (is_units_row(fields)) {
          std::vector<std::string> units;
          for (const auto& c : cells) {
            std::string_view u = trim(c);
            if (u.size() >= 2 && u.front() == '[') u = trim(u.substr(1, u.size() - 2));
            units.emplace_back(u);
          }
          units.resize(table.rows->columns());
          table.units_seen = true;
          // Rebuild the table with its units (no rows yet).
          table.rows.emplace(file_name, table.names, std::move(units), table.header_line);
          continue;
        }
        if (!numeric) {  // a sub-header row such as "Constant component"
          for (std::size_t k = 0; k < cells.size() && k < table.subheaders.size(); ++k) {
            const std::string_view c = trim(cells[k]);
            if (c.empty()) continue;
            if (!table.subheaders[k].empty()) table.subheaders[k] += "; ";
            table.subheaders[k] += std::string(c);
          }
          continue;
        }
      }
      SHEARREV_RETURN_IF_ERROR(table.rows->add_row(cells, at));
      continue;
    }
    in_table = false;
    if (first.empty()) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: '{}' outside a table; expected a 'Key:' line such as 'Test:' or "
                        "'Interval data:'",
                        file_name, at, detail::printable(trim(line)));
    }
    const std::string key(first.back() == ':' ? trim(first.substr(0, first.size() - 1)) : first);
    std::string value;
    for (std::size_t k = 1; k < fields.size(); ++k) {
      const std::string_view f = trim(fields[k]);
      if (f.empty()) continue;
      if (!value.empty()) value += "\t";
      value += unquote(f);
    }
    if (detail::iequals(key, "Test")) {
      tests.push_back(Test{.name = value, .properties = {}, .line = at, .tables = {}});
      announced.reset();
      continue;
    }
    if (tests.empty()) {
      if (detail::iequals(key, "Interval data")) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: 'Interval data:' before any 'Test:' line; expected a "
                          "RheoCompass export with 'Test:' blocks",
                          file_name, at);
      }
      SHEARREV_RETURN_IF_ERROR(detail::set_property(dataset.properties, key, value, file_name, at));
      continue;
    }
    Test& test = tests.back();
    if (detail::iequals(key, "Interval data")) {
      std::vector<std::string> names;
      for (std::size_t k = 1; k < fields.size(); ++k) names.emplace_back(trim(fields[k]));
      while (!names.empty() && names.back().empty()) names.pop_back();
      if (names.empty()) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: 'Interval data:' without column names; expected tab-separated "
                          "names after it",
                          file_name, at);
      }
      Table table;
      table.header_line = at;
      table.expected_points = announced;
      table.subheaders.resize(names.size());
      table.names = names;  // the table is rebuilt with units when the units row comes
      table.rows.emplace(file_name, std::move(names), std::vector<std::string>{}, at);
      test.tables.push_back(std::move(table));
      in_table = true;
      continue;
    }
    if (detail::iequals(key, "Interval and data points")) {
      const std::vector<std::string_view> cells(fields.begin() + 1, fields.end());
      double v = 0.0;
      if (cells.size() >= 2 &&
          detail::parse_number(cells[1], false, v) == detail::NumberStatus::kOk && v >= 0) {
        announced = v;
      }
    }
    SHEARREV_RETURN_IF_ERROR(detail::set_property(test.properties, key, value, file_name, at));
  }
  if (tests.empty()) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: no 'Test:' line; expected a RheoCompass export with 'Test:' blocks "
                      "and 'Interval data:' tables",
                      file_name, std::max<std::size_t>(lines.line_number(), 1));
  }
  std::vector<std::string> names;
  std::vector<Block> blocks;
  for (std::size_t t = 0; t < tests.size(); ++t) {
    Test& test = tests[t];
    std::string name = test.name;
    bool generated = false;
    if (name.empty()) {
      name = "test " + std::to_string(t + 1);
      generated = true;
    }
    if (test.tables.empty()) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: test '{}' (line {}) has no 'Interval data:' table (file "
                        "truncated?); expected column names, a units row and data rows",
                        file_name, lines.line_number(), name, test.line);
    }
    for (std::size_t i = 0; i < test.tables.size(); ++i) {
      Table& table = test.tables[i];
      if (table.rows->rows() == 0) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: test '{}': the table at line {} has no data rows (file "
                          "truncated?); expected rows of numbers",
                          file_name, lines.line_number(), name, table.header_line);
      }
      if (table.expected_points &&
          static_cast<double>(table.rows->rows()) != *table.expected_points) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: test '{}': the table at line {} has {} data rows but "
                          "'Interval and data points:' announces {} (file truncated?)",
                          file_name, lines.line_number(), name, table.header_line,
                          table.rows->rows(), *table.expected_points);
      }
      Block block;
      block.name = test.tables.size() > 1 ? fmt::format("{} (interval {})", name, i + 1) : name;
      block.properties = test.properties;
      if (generated) {
        block.properties.set("name_generated",
                             "the export gives this test no name; named by its position");
      }
      block.properties.set("test_index", std::to_string(t + 1));
      static constexpr std::string_view kTimeColumns[] = {"Time", "Interval Time"};
      table.rows->finish(block, options, kTimeColumns);
      std::vector<std::string> column_names = table.names;
      detail::make_unique_names(column_names);
      for (Channel& c : block.channels) {
        for (std::size_t k = 0; k < column_names.size(); ++k) {
          if (column_names[k] == c.name && !table.subheaders[k].empty()) {
            c.properties.set("subheader", table.subheaders[k]);
          }
        }
      }
      names.push_back(block.name);
      blocks.push_back(std::move(block));
    }
  }
  detail::make_unique_names(names);
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    blocks[k].name = names[k];
    dataset.blocks.push_back(std::move(blocks[k]));
  }
  return dataset;
}

Expected<Dataset> read_rheocompass(const std::filesystem::path& path, const ReadOptions& options) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_rheocompass(bytes, path.string(), options);
}

}  // namespace shearrev::io
