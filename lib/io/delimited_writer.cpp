// Text writers: delimited text (the layout parse_delimited reads) and LVM (the layout parse_lvm
// reads, also readable by LabVIEW's Read LabVIEW Measurement File and by lvm_read).
//
// Both build the whole file in memory with std::to_chars and write it atomically.
#include <algorithm>
#include <cmath>
#include <optional>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "io/text_common.hpp"

namespace shearrev::io {
namespace {
namespace fs = std::filesystem;

/// Text safe for one line of a header: line breaks and `forbidden` become spaces.
std::string one_line(std::string_view text, char forbidden) {
  std::string out(text);
  for (char& c : out) {
    if (c == '\n' || c == '\r' || c == forbidden) c = ' ';
  }
  return out;
}

Status check_samples(const Block& block, const Channel& channel, std::string_view file) {
  if (!channel.decoded || channel.samples.size() != channel.count) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': channel '{}' was not decoded; expected every channel to "
                      "hold its samples (read it without a channel selection)",
                      file, block.name, channel.name);
  }
  for (std::size_t k = 0; k < channel.samples.size(); ++k) {
    if (!std::isfinite(channel.samples[k])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': channel '{}' sample {} is {}; expected finite samples",
                        file, block.name, channel.name, k, channel.samples[k]);
    }
  }
  return Status::ok();
}

bool same_base(const TimeBase& a, const TimeBase& b) {
  return a.t0_s == b.t0_s && a.dt_s == b.dt_s;
}

/// The time base every channel of `block` shares, if any.
std::optional<TimeBase> shared_time_base(const Block& block) {
  if (block.channels.empty() || !block.channels.front().time_base) return std::nullopt;
  const TimeBase base = *block.channels.front().time_base;
  for (const Channel& c : block.channels) {
    if (!c.time_base || !same_base(*c.time_base, base)) return std::nullopt;
  }
  return base;
}

/// The explicit time channel that every other channel of `block` names, if any.
const Channel* shared_time_channel(const Block& block) {
  const Channel* time = nullptr;
  for (const Channel& c : block.channels) {
    if (c.time_channel.empty()) continue;
    const Channel* t = block.find_channel(c.time_channel);
    if (t == nullptr || (time != nullptr && t != time)) return nullptr;
    time = t;
  }
  if (time == nullptr) return nullptr;
  for (const Channel& c : block.channels) {
    if (&c != time && c.time_channel.empty()) return nullptr;
  }
  return time;
}

bool is_seconds(std::string_view unit) { return unit.empty() || unit == "s"; }

/// A delimited header cell: `name [unit]`, quoted when it holds the separator or a quote.
std::string header_cell(const Channel& channel, char separator) {
  std::string cell = one_line(channel.name, '\0');
  if (!channel.unit.empty()) {
    cell += " [" + one_line(channel.unit, '\0') + "]";
  } else if (!cell.empty() && (cell.back() == ']' || cell.back() == ')')) {
    cell += " []";  // keeps "a (b)" a name rather than name "a" with unit "b"
  }
  if (cell.find(separator) == std::string::npos && cell.find('"') == std::string::npos) {
    return cell;
  }
  std::string quoted = "\"";
  for (const char c : cell) {
    quoted += c;
    if (c == '"') quoted += '"';
  }
  return quoted + "\"";
}

bool is_reserved_metadata(std::string_view key) {
  return key == "sample_rate_hz" || key == "dt_s" || key == "t0_s";
}

}  // namespace

Status write_delimited(const Dataset& dataset, const fs::path& path,
                       const DelimitedWriteOptions& options, std::size_t block_index) {
  const std::string file = path.string();
  if (options.separator != ',' && options.separator != ';' && options.separator != '\t') {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: DelimitedWriteOptions.separator is '{}'; expected ',', ';' or tab", file,
                      detail::printable(std::string_view(&options.separator, 1)));
  }
  if (options.significant_digits < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: DelimitedWriteOptions.significant_digits is {}; expected >= 1 (17 or "
                      "more: shortest exact round trip)",
                      file, options.significant_digits);
  }
  if (block_index >= dataset.blocks.size()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block index {} but the dataset has {} block(s); expected an index "
                      "below {}",
                      file, block_index, dataset.blocks.size(), dataset.blocks.size());
  }
  const Block& block = dataset.blocks[block_index];
  if (block.channels.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}' has no channels; expected at least one", file, block.name);
  }
  const std::size_t rows = block.channels.front().samples.size();
  for (const Channel& c : block.channels) {
    SHEARREV_RETURN_IF_ERROR(check_samples(block, c, file));
    if (c.samples.size() != rows) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': channel '{}' has {} samples but '{}' has {}; delimited "
                        "text needs channels of equal length",
                        file, block.name, c.name, c.samples.size(), block.channels.front().name,
                        rows);
    }
  }

  const std::optional<TimeBase> base = shared_time_base(block);
  const Channel* time_channel = base ? nullptr : shared_time_channel(block);
  const bool has_time_info =
      std::any_of(block.channels.begin(), block.channels.end(),
                  [](const Channel& c) { return c.time_base || !c.time_channel.empty(); });
  if (options.write_time_column && has_time_info && !base && time_channel == nullptr) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: block '{}': the channels have different time bases; delimited text "
                      "holds one time axis (resample, write LVM/HDF5, or set "
                      "write_time_column = false)",
                      file, block.name);
  }
  // Column order: the time column first (computed from the shared base, or the shared explicit
  // time channel when it is in seconds: under its own name when the reader recognises that as
  // a time column, `time_s` say, so a profile naming it still finds it; else renamed "time"),
  // then the channels in order.
  const bool computed_time =
      options.write_time_column && base.has_value() && block.find_channel("time") == nullptr;
  const bool rename_time =
      options.write_time_column && time_channel != nullptr && is_seconds(time_channel->unit);
  const bool keep_time_name =
      rename_time && detail::time_column_unit(time_channel->name, "s").has_value();
  std::vector<const Channel*> order;
  if (rename_time) order.push_back(time_channel);
  for (const Channel& c : block.channels) {
    if (!(rename_time && &c == time_channel)) order.push_back(&c);
  }

  const char sep = options.separator;
  std::string out;
  out.reserve(256 + (rows + 1) * (order.size() + (computed_time ? 1 : 0)) * 20);
  for (const auto& [key, value] : block.properties.entries()) {
    std::string k(detail::trim(one_line(key, ':')));
    if (k.empty() || (base && is_reserved_metadata(k))) continue;
    out += "# " + k + ": " + one_line(value, '\0') + "\n";
  }
  if (base) {
    out += "# sample_rate_hz: ";
    detail::append_number(out, 1.0 / base->dt_s, 17);
    out += "\n# dt_s: ";
    detail::append_number(out, base->dt_s, 17);
    out += "\n# t0_s: ";
    detail::append_number(out, base->t0_s, 17);
    out += "\n";
  }
  bool first = true;
  if (computed_time) {
    out += "time [s]";
    first = false;
  }
  for (const Channel* c : order) {
    if (!first) out += sep;
    first = false;
    if (rename_time && c == time_channel) {
      out += keep_time_name ? header_cell(Channel{.name = time_channel->name, .unit = "s"}, sep)
                            : std::string("time [s]");
    } else {
      out += header_cell(*c, sep);
    }
  }
  out += '\n';
  for (std::size_t r = 0; r < rows; ++r) {
    first = true;
    if (computed_time) {
      detail::append_number(out, base->t0_s + static_cast<double>(r) * base->dt_s,
                            options.significant_digits);
      first = false;
    }
    for (const Channel* c : order) {
      if (!first) out += sep;
      first = false;
      detail::append_number(out, c->samples[r], options.significant_digits);
    }
    out += '\n';
  }
  return write_file_atomic(path, out);
}

namespace {
bool is_reserved_lvm_tag(std::string_view key) {
  static constexpr std::string_view kReserved[] = {"LabVIEW Measurement",
                                                   "Writer_Version",
                                                   "Reader_Version",
                                                   "Separator",
                                                   "Decimal_Separator",
                                                   "Multi_Headings",
                                                   "X_Columns",
                                                   "Time_Pref",
                                                   "***End_of_Header***",
                                                   "X_Value",
                                                   "Channels",
                                                   "Samples",
                                                   "Date",
                                                   "Time",
                                                   "Y_Unit_Label",
                                                   "X_Dimension",
                                                   "X0",
                                                   "Delta_X",
                                                   "encoding",
                                                   "separator",
                                                   "decimal_comma_accepted"};
  return std::find(std::begin(kReserved), std::end(kReserved), key) != std::end(kReserved);
}

/// Appends `key<TAB>value` when the key is a free tag a reader will not mistake for data.
void append_tag(std::string& out, std::string_view key, std::string_view value,
                bool allow_date_time) {
  std::string k(detail::trim(one_line(key, '\t')));
  if (k.empty() || k.front() == '"') return;
  if (is_reserved_lvm_tag(k) && !(allow_date_time && (k == "Date" || k == "Time"))) return;
  double ignored = 0.0;
  if (detail::parse_number(k, true, ignored) != detail::NumberStatus::kNotANumber) return;
  std::string v = one_line(value, '\t');
  std::replace(v.begin(), v.end(), '"', '\'');
  out += k + "\t" + v + "\n";
}

struct SegmentPlan {
  const Block* block = nullptr;
  std::vector<const Channel*> y;
  const Channel* x = nullptr;      // explicit X column (One mode)
  std::optional<TimeBase> x_base;  // computed X column (One mode)
  std::size_t rows = 0;
};
}  // namespace

Status write_lvm(const Dataset& dataset, const fs::path& path) {
  const std::string file = path.string();
  if (dataset.blocks.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: the dataset has no blocks; expected one "
                      "or more",
                      file);
  }
  // X_Columns No when every channel of every block has a uniform time base (its own, or that
  // of an evenly spaced explicit time channel, which is then written as a channel too), with
  // X0 / Delta_X per channel; else One, the time channel as the X column.
  bool all_uniform = true;
  for (const Block& b : dataset.blocks) {
    for (const Channel& c : b.channels) {
      SHEARREV_RETURN_IF_ERROR(check_samples(b, c, file));
      all_uniform = all_uniform && effective_uniform_time_base(b, c).has_value();
    }
  }
  std::vector<SegmentPlan> plans;
  for (const Block& b : dataset.blocks) {
    SegmentPlan plan;
    plan.block = &b;
    if (all_uniform) {
      for (const Channel& c : b.channels) {
        plan.y.push_back(&c);
        plan.rows = std::max(plan.rows, c.samples.size());
      }
    } else {
      plan.x_base = shared_time_base(b);
      plan.x = plan.x_base ? nullptr : shared_time_channel(b);
      if (!plan.x_base && plan.x == nullptr) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: block '{}' has no single time axis (one uniform time base or one "
                          "explicit time channel shared by all channels); an LVM segment with "
                          "X_Columns One needs one",
                          file, b.name);
      }
      for (const Channel& c : b.channels) {
        if (&c != plan.x) plan.y.push_back(&c);
      }
      if (plan.x != nullptr) {
        plan.rows = plan.x->samples.size();
        for (const Channel* c : plan.y) {
          if (c->samples.size() > plan.rows) {
            return make_error(ErrorCode::kInvalidArgument,
                              "{}: block '{}': channel '{}' has {} samples but its time channel "
                              "'{}' has {}; expected no more samples than times",
                              file, b.name, c->name, c->samples.size(), plan.x->name, plan.rows);
          }
        }
      } else {
        for (const Channel* c : plan.y) plan.rows = std::max(plan.rows, c->samples.size());
      }
    }
    plans.push_back(std::move(plan));
  }

  std::string out;
  std::size_t values = 0;
  for (const auto& p : plans) values += p.rows * (p.y.size() + 1);
  out.reserve(1024 + values * 20);
  out +=
      "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
      "Decimal_Separator\t.\nMulti_Headings\tYes\n";
  out += all_uniform ? "X_Columns\tNo\n" : "X_Columns\tOne\n";
  out += "Time_Pref\tRelative\n";
  for (const auto& [key, value] : dataset.properties.entries()) append_tag(out, key, value, true);
  out += "***End_of_Header***\t\n";

  for (const SegmentPlan& plan : plans) {
    const std::size_t n = plan.y.size();
    out += "\nChannels\t" + std::to_string(n) + "\n";
    for (const auto& [key, value] : plan.block->properties.entries()) {
      if (key.rfind("comment row ", 0) == 0 || key == "comment_rows") continue;
      append_tag(out, key, value, false);
    }
    out += "Samples";
    for (const Channel* c : plan.y) out += "\t" + std::to_string(c->samples.size());
    out += "\nY_Unit_Label";
    for (const Channel* c : plan.y) out += "\t" + one_line(c->unit, '\t');
    out += "\nX_Dimension";
    for (std::size_t k = 0; k < n; ++k) out += "\tTime";
    out += "\nX0";
    for (const Channel* c : plan.y) {
      out += '\t';
      double x0 = 0.0;
      if (const auto base = effective_uniform_time_base(*plan.block, *c); base && all_uniform) {
        x0 = base->t0_s;
      } else if (c->time_base) {
        x0 = c->time_base->t0_s;
      } else if (plan.x != nullptr && !plan.x->samples.empty()) {
        x0 = plan.x->samples.front();
      }
      detail::append_number(out, x0, 17);
    }
    out += "\nDelta_X";
    for (const Channel* c : plan.y) {
      out += '\t';
      double dx = 1.0;
      if (const auto base = effective_uniform_time_base(*plan.block, *c); base && all_uniform) {
        dx = base->dt_s;
      } else if (c->time_base) {
        dx = c->time_base->dt_s;
      } else if (plan.x != nullptr && plan.x->samples.size() >= 2) {
        dx = (plan.x->samples.back() - plan.x->samples.front()) /
             static_cast<double>(plan.x->samples.size() - 1);
      }
      detail::append_number(out, dx, 17);
    }
    out += "\n***End_of_Header***\t\nX_Value";
    for (const Channel* c : plan.y) out += "\t" + one_line(c->name, '\t');
    out += "\tComment\n";
    for (std::size_t r = 0; r < plan.rows; ++r) {
      if (plan.x != nullptr) {
        detail::append_number(out, plan.x->samples[r], 17);
      } else if (plan.x_base) {
        detail::append_number(out, plan.x_base->t0_s + static_cast<double>(r) * plan.x_base->dt_s,
                              17);
      }
      for (const Channel* c : plan.y) {
        out += '\t';
        if (r < c->samples.size()) detail::append_number(out, c->samples[r], 17);
      }
      out += '\n';
    }
  }
  return write_file_atomic(path, out);
}

}  // namespace shearrev::io
