#include "core/dataset.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

namespace shearrev {
namespace {
bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}
}  // namespace

void Properties::set(std::string key, std::string value) {
  for (auto& [k, v] : entries_) {
    if (k == key) {
      v = std::move(value);
      return;
    }
  }
  entries_.emplace_back(std::move(key), std::move(value));
}

bool Properties::erase(std::string_view key) {
  const auto it = std::find_if(entries_.begin(), entries_.end(),
                               [&](const Entry& e) { return e.first == key; });
  if (it == entries_.end()) return false;
  entries_.erase(it);
  return true;
}

std::optional<std::string> Properties::get(std::string_view key) const {
  for (const auto& [k, v] : entries_) {
    if (k == key) return v;
  }
  return std::nullopt;
}

std::optional<double> Properties::get_number(std::string_view key) const {
  auto value = get(key);
  if (!value) return std::nullopt;
  std::string text = *value;
  std::replace(text.begin(), text.end(), ',', '.');
  auto begin = text.find_first_not_of(" \t");
  if (begin == std::string::npos) return std::nullopt;
  auto end = text.find_last_not_of(" \t");
  double out = 0.0;
  auto [ptr, ec] = std::from_chars(text.data() + begin, text.data() + end + 1, out);
  if (ec != std::errc() || ptr != text.data() + end + 1 || !std::isfinite(out)) return std::nullopt;
  return out;
}

const Channel* Block::find_channel(std::string_view wanted) const {
  for (const auto& c : channels) {
    if (c.name == wanted) return &c;
  }
  for (const auto& c : channels) {
    if (iequals(c.name, wanted)) return &c;
  }
  return nullptr;
}

Channel* Block::find_channel(std::string_view wanted) {
  return const_cast<Channel*>(std::as_const(*this).find_channel(wanted));
}

std::string Block::channel_list() const {
  std::string out;
  for (const auto& c : channels) {
    if (!out.empty()) out += ", ";
    out += "'" + printable_name(c.name) + "'";
  }
  return out.empty() ? "(no channels)" : out;
}

bool ReadOptions::wants(std::string_view channel_name) const {
  if (metadata_only) return false;
  if (channels.empty()) return true;
  return std::any_of(channels.begin(), channels.end(), [&](const std::string& c) {
    return c == channel_name || iequals(c, channel_name);
  });
}

Expected<std::vector<double>> sample_times(const Block& block, const Channel& channel,
                                           std::string_view file) {
  if (!channel.decoded) {
    return make_error(ErrorCode::kInvalidArgument, "{}: block '{}': channel '{}' was not decoded",
                      file, block.name, channel.name);
  }
  const std::size_t n = channel.samples.size();
  if (channel.time_base) {
    if (!(channel.time_base->dt_s > 0.0) || !std::isfinite(channel.time_base->dt_s)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': channel '{}' has sampling interval {} s; expected > 0",
                        file, block.name, channel.name, channel.time_base->dt_s);
    }
    std::vector<double> t(n);
    for (std::size_t k = 0; k < n; ++k) {
      t[k] = channel.time_base->t0_s + static_cast<double>(k) * channel.time_base->dt_s;
    }
    return t;
  }
  if (!channel.time_channel.empty()) {
    const Channel* tc = block.find_channel(channel.time_channel);
    if (tc == nullptr || !tc->decoded) {
      return make_error(ErrorCode::kNotFound,
                        "{}: block '{}': time channel '{}' of channel '{}' is missing", file,
                        block.name, channel.time_channel, channel.name);
    }
    if (tc->samples.size() != n) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: block '{}': time channel '{}' has {} samples but channel '{}' has {}",
                        file, block.name, tc->name, tc->samples.size(), channel.name, n);
    }
    return tc->samples;
  }
  return make_error(ErrorCode::kNotFound,
                    "{}: block '{}': channel '{}' has no time base (no sample rate and no time "
                    "channel); give '# sample_rate_hz: N' or a time column",
                    file, block.name, channel.name);
}

std::optional<TimeBase> uniform_time_base(std::span<const double> times) {
  const std::size_t n = times.size();
  if (n < 2) return std::nullopt;
  const double t0 = times.front();
  const double dt = (times.back() - t0) / static_cast<double>(n - 1);
  if (!(std::isfinite(dt) && dt > 0.0 && std::isfinite(t0))) return std::nullopt;
  for (std::size_t k = 0; k < n; ++k) {
    const double expected = t0 + static_cast<double>(k) * dt;
    const double tolerance = std::max(1e-3 * dt, 4e-9 * std::abs(times[k]));
    if (!(std::abs(times[k] - expected) <= tolerance)) return std::nullopt;
  }
  return TimeBase{.t0_s = t0, .dt_s = dt};
}

std::optional<TimeBase> effective_uniform_time_base(const Block& block, const Channel& channel) {
  if (channel.time_base) return channel.time_base;
  if (!channel.time_channel.empty()) {
    const Channel* time = block.find_channel(channel.time_channel);
    if (time == nullptr || time == &channel || !time->decoded) return std::nullopt;
    if (channel.decoded && time->samples.size() != channel.samples.size()) return std::nullopt;
    return uniform_time_base(time->samples);
  }
  // By name, as find_channel resolves it (exact, else case-insensitive), without a lookup per
  // channel: this runs for every channel of blocks that may hold thousands.
  const bool is_time_of_another =
      std::any_of(block.channels.begin(), block.channels.end(), [&](const Channel& other) {
        if (&other == &channel || other.time_channel.empty()) return false;
        if (other.time_channel == channel.name) return true;
        return iequals(other.time_channel, channel.name) &&
               block.find_channel(other.time_channel) == &channel;
      });
  if (is_time_of_another && channel.decoded) return uniform_time_base(channel.samples);
  return std::nullopt;
}

Expected<const Channel*> require_channel(const Block& block, std::string_view name,
                                         std::string_view file) {
  const Channel* c = block.find_channel(name);
  if (c == nullptr) {
    return make_error(ErrorCode::kNotFound,
                      "{}: block '{}': no channel named '{}'; the channels are: {}", file,
                      printable_name(block.name), printable_name(name), block.channel_list());
  }
  return c;
}

std::string printable_name(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  for (const char ch : name) {
    const auto u = static_cast<unsigned char>(ch);
    if (u < 0x20 || u == 0x7f) {
      out += fmt::format("\\x{:02x}", u);
    } else {
      out += ch;
    }
  }
  return out;
}

Channel make_channel(std::string name, std::vector<double> samples, std::string unit) {
  Channel ch;
  ch.name = std::move(name);
  ch.unit = std::move(unit);
  ch.count = samples.size();
  ch.samples = std::move(samples);
  ch.decoded = true;
  return ch;
}

}  // namespace shearrev
