// The HTML report: sections -> one self-contained page, written atomically with its figures.
#include "report/report.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <string>
#include <system_error>

#include "core/atomic_file.hpp"
#include "core/version.hpp"

namespace shearrev::report {
namespace fs = std::filesystem;

std::string format_number(double value) {
  if (!std::isfinite(value)) return "–";
  return fmt::format("{:.4g}", value);
}

std::string format_uncertain(double value, double stderr_value) {
  if (!std::isfinite(value)) return "–";
  if (!std::isfinite(stderr_value) || stderr_value <= 0.0) return format_number(value);
  const double magnitude = std::max(std::abs(value), stderr_value);
  if (magnitude >= 1e6 || magnitude < 1e-4) {
    return fmt::format("{:.4g} ± {:.2g}", value, stderr_value);
  }
  // Two significant digits of the error; the value to the same decimal place.
  int decimals = 1 - static_cast<int>(std::floor(std::log10(stderr_value)));
  decimals = std::clamp(decimals, 0, 10);
  return fmt::format("{:.{}f} ± {:.{}f}", value, decimals, stderr_value, decimals);
}

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const auto a = static_cast<unsigned char>(bytes[i]),
               b = static_cast<unsigned char>(bytes[i + 1]),
               c = static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[a >> 2];
    out += kAlphabet[((a & 3) << 4) | (b >> 4)];
    out += kAlphabet[((b & 15) << 2) | (c >> 6)];
    out += kAlphabet[c & 63];
  }
  if (i < bytes.size()) {
    const auto a = static_cast<unsigned char>(bytes[i]);
    const bool two = i + 1 < bytes.size();
    const auto b = two ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    out += kAlphabet[a >> 2];
    out += kAlphabet[((a & 3) << 4) | (b >> 4)];
    out += two ? kAlphabet[(b & 15) << 2] : '=';
    out += '=';
  }
  return out;
}

std::string html_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

Status ReportOptions::validate() const {
  if (title.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "report title is empty; expected some text");
  }
  if (figure_width_px < 200 || figure_width_px > 4000 || figure_height_px < 150 ||
      figure_height_px > 4000) {
    return make_error(ErrorCode::kInvalidArgument,
                      "figure size {}x{} px; expected width 200..4000 and height 150..4000",
                      figure_width_px, figure_height_px);
  }
  return Status::ok();
}

namespace {

constexpr const char* kStyle = R"(
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { border-bottom: 2px solid #1f77b4; }
h2 { margin-top: 2.5em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
caption { text-align: left; font-weight: 600; padding: 0.3em 0; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #444; }
.dir, .files { font-family: monospace; font-size: 0.88em; color: #555; }
.warnings li { color: #a0522d; } .notes li { color: #555; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
#figure-check { font-size: 0.85em; color: #555; }
)";

// Runs on load: every figure must have decoded (complete, naturalWidth > 0); the verdict goes
// into #figure-check for the browser test, and a failure is also a console error.
constexpr const char* kCheckScript = R"(
window.addEventListener('load', function () {
  var figures = document.querySelectorAll('img.figure');
  var bad = [];
  for (var i = 0; i < figures.length; ++i) {
    var img = figures[i];
    if (!img.complete || img.naturalWidth === 0 || img.naturalHeight === 0) {
      bad.push(img.getAttribute('data-stem'));
    }
  }
  var check = document.getElementById('figure-check');
  check.setAttribute('data-figures', String(figures.length));
  if (bad.length > 0) {
    check.setAttribute('data-status', 'failed');
    check.textContent = 'figures that did not decode: ' + bad.join(', ');
    console.error('shearrev report: figures that did not decode: ' + bad.join(', '));
  } else {
    check.setAttribute('data-status', 'ok');
    check.textContent = 'all ' + figures.length + ' figures decoded';
  }
});
)";

// Escaped text with our "_{...}" subscripts as <sub>...</sub>.
std::string html_text(std::string_view text) {
  const std::string escaped = html_escape(text);
  std::string out;
  out.reserve(escaped.size());
  bool in_subscript = false;
  for (std::size_t i = 0; i < escaped.size(); ++i) {
    if (!in_subscript && escaped[i] == '_' && i + 1 < escaped.size() && escaped[i + 1] == '{') {
      out += "<sub>";
      in_subscript = true;
      ++i;
    } else if (in_subscript && escaped[i] == '}') {
      out += "</sub>";
      in_subscript = false;
    } else {
      out += escaped[i];
    }
  }
  if (in_subscript) out += "</sub>";
  return out;
}

std::string table_html(const TableView& t) {
  std::string out = "<table>";
  if (!t.caption.empty()) out += "<caption>" + html_text(t.caption) + "</caption>";
  out += "<thead><tr>";
  for (const auto& h : t.header) out += "<th>" + html_text(h) + "</th>";
  out += "</tr></thead><tbody>";
  for (const auto& row : t.rows) {
    out += "<tr>";
    for (const auto& cell : row) out += "<td>" + html_text(cell) + "</td>";
    out += "</tr>";
  }
  return out + "</tbody></table>\n";
}

std::string list_html(const std::vector<std::string>& items, const char* css_class,
                      const char* empty_text) {
  if (items.empty()) return fmt::format("<p class=\"{}\">{}</p>\n", css_class, empty_text);
  std::string out = fmt::format("<ul class=\"{}\">", css_class);
  for (const auto& i : items) out += "<li>" + html_text(i) + "</li>";
  return out + "</ul>\n";
}

// A file stem from a section title and a figure name: lowercase ASCII letters, digits, '-', '_'.
std::string slug(std::string_view text) {
  std::string out;
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) != 0 && u < 128) {
      out += static_cast<char>(std::tolower(u));
    } else if ((c == '_' || c == '-' || c == '.' || c == ' ' || c == ':') && !out.empty() &&
               out.back() != '-') {
      out += '-';
    }
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.empty() ? std::string("section") : out;
}

}  // namespace

Expected<std::string> render_html(const std::vector<Section>& sections,
                                  const std::vector<FigureFiles>& figure_files,
                                  const std::string& files_dir_name, const ReportOptions& options) {
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  out += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  out += "<title>" + html_escape(options.title) + "</title>\n<style>" + kStyle + "</style>\n";
  out += "</head>\n<body>\n<h1>" + html_escape(options.title) + "</h1>\n";
  out += fmt::format(
      "<p>Written by shearrev {} from {} result section(s). Every figure's SVG, "
      "PNG and the CSV of its data are also in <span class=\"files\">{}/</span>.</p>\n",
      kVersion, sections.size(), html_escape(files_dir_name));
  out += "<div id=\"figure-check\" data-status=\"pending\">figures not checked yet</div>\n";
  out += "<nav><ol>";
  for (std::size_t s = 0; s < sections.size(); ++s) {
    out +=
        fmt::format("<li><a href=\"#section-{}\">{}</a></li>", s + 1, html_text(sections[s].title));
  }
  out += "</ol></nav>\n";
  std::size_t f = 0;
  for (std::size_t s = 0; s < sections.size(); ++s) {
    const Section& sec = sections[s];
    out += fmt::format("<section id=\"section-{}\" data-kind=\"{}\">\n<h2>{}</h2>\n", s + 1,
                       html_escape(sec.kind), html_text(sec.title));
    if (!sec.dir.empty()) {
      out += "<p class=\"dir\">" + html_escape(sec.kind) + " · " + html_escape(sec.dir.string()) +
             "</p>\n";
    }
    out += "<h3>Numbers</h3>\n";
    for (const auto& t : sec.tables) out += table_html(t);
    if (!sec.figures.empty()) out += "<h3>Figures</h3>\n";
    for (const FigureEntry& fig : sec.figures) {
      if (f >= figure_files.size()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "report: {} figure file(s) for more figures; expected one per figure",
                          figure_files.size());
      }
      const FigureFiles& files = figure_files[f++];
      SHEARREV_ASSIGN_OR_RETURN(std::string svg, read_file_bytes(files.svg));
      const std::string stem = files.svg.stem().string();
      out += fmt::format(
          "<figure><img class=\"figure\" data-stem=\"{0}\" alt=\"{1}\" "
          "src=\"data:image/svg+xml;base64,{2}\">\n<figcaption>{3} <span class=\"files\">"
          "<a href=\"{4}/{0}.svg\">SVG</a> · <a href=\"{4}/{0}.png\">PNG</a> · "
          "<a href=\"{4}/{0}.csv\">data (CSV)</a></span></figcaption></figure>\n",
          html_escape(stem), html_escape(plain_text(fig.spec.title)), base64(svg),
          html_text(fig.caption), html_escape(files_dir_name));
    }
    out += "<h3>Warnings</h3>\n" + list_html(sec.warnings, "warnings", "none");
    if (!sec.notes.empty()) out += "<h3>Notes</h3>\n" + list_html(sec.notes, "notes", "");
    out += "<h3>Provenance</h3>\n";
    if (!sec.inputs.empty()) {
      TableView inputs{.caption = "Inputs", .header = {"file", "SHA-256"}};
      for (const auto& [path, hash] : sec.inputs) {
        inputs.rows.push_back({path, hash.empty() ? std::string("(not recorded)") : hash});
      }
      out += table_html(inputs);
    }
    out += "<details><summary>profile, options, version</summary><pre>" +
           html_escape(sec.provenance.is_null() ? std::string("{}") : sec.provenance.dump(2)) +
           "</pre></details>\n</section>\n";
  }
  out += std::string("<script>") + kCheckScript + "</script>\n</body>\n</html>\n";
  return out;
}

Expected<ReportSummary> write_report(const std::vector<fs::path>& dirs, const fs::path& out,
                                     const ReportOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (out.filename().empty() || out.extension() != ".html") {
    return make_error(ErrorCode::kInvalidArgument, "{}: report file name; expected NAME.html",
                      out.string());
  }
  SHEARREV_ASSIGN_OR_RETURN(std::vector<Section> sections, load_results(dirs));
  for (Section& s : sections) {
    for (FigureEntry& f : s.figures) {
      f.spec.width_px = options.figure_width_px;
      if (f.spec.panels.size() < 2) f.spec.height_px = options.figure_height_px;
      SHEARREV_RETURN_IF_ERROR(f.spec.validate());
    }
  }
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::exists(parent, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "{}: cannot write the report: directory '{}' does not exist; create it "
                      "first",
                      out.string(), parent.string());
  }
  if (!fs::is_directory(parent, ec)) {
    return make_error(ErrorCode::kIo, "{}: cannot write the report: '{}' is not a directory",
                      out.string(), parent.string());
  }
  if (::access(parent.c_str(), W_OK | X_OK) != 0) {
    return make_error(ErrorCode::kIo, "{}: cannot write the report: directory '{}' is not writable",
                      out.string(), parent.string());
  }
  const std::string files_name = out.stem().string() + "_files";
  const fs::path files_dir = parent / files_name;
  const fs::path temp_dir = parent / fmt::format(".{}.tmp-{}", files_name, ::getpid());
  fs::remove_all(temp_dir, ec);
  if (!fs::create_directory(temp_dir, ec) || ec) {
    return make_error(ErrorCode::kIo, "{}: cannot create the figures' directory: {}",
                      temp_dir.string(), ec.message());
  }
  auto fail = [&](const Error& e) -> Error {
    fs::remove_all(temp_dir, ec);
    return e;
  };

  std::vector<FigureFiles> rendered;
  std::set<std::string> stems;
  ReportSummary summary;
  for (const Section& s : sections) {
    for (const auto& n : s.notes) summary.notes.push_back(s.title + ": " + n);
    for (const FigureEntry& f : s.figures) {
      std::string stem = slug(s.title) + "-" + slug(f.name);
      for (int k = 2; stems.count(stem) != 0; ++k)
        stem = slug(s.title) + "-" + slug(f.name) + std::to_string(k);
      stems.insert(stem);
      auto files = write_figure(f.spec, temp_dir, stem);
      if (!files) return fail(files.error().with_context(s.title));
      rendered.push_back(*files);
    }
  }
  auto html = render_html(sections, rendered, files_name, options);
  if (!html) return fail(html.error());

  // Everything is rendered: move the figures into place, then write the HTML.
  fs::remove_all(files_dir, ec);
  if (ec)
    return fail(
        make_error(ErrorCode::kIo, "{}: cannot replace: {}", files_dir.string(), ec.message()));
  fs::rename(temp_dir, files_dir, ec);
  if (ec) {
    return fail(make_error(ErrorCode::kIo, "{}: cannot move the figures into place: {}",
                           files_dir.string(), ec.message()));
  }
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out, *html));
  summary.html = out;
  summary.files_dir = files_dir;
  summary.sections = sections.size();
  summary.figures = rendered.size();
  return summary;
}

}  // namespace shearrev::report
