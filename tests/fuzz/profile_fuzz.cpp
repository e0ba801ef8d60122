// libFuzzer target: parse_profile on arbitrary bytes must return a profile or an Error, never
// crash, hang or throw. A profile that parses must also format and re-parse to the same values
// (the writer's round-trip contract), which exercises format_profile on odd strings too.
// Seed corpus: calibration/*.toml.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "calibration/profile_toml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto profile = shearrev::calibration::parse_profile(text, "fuzz.toml");
  if (!profile) return 0;
  auto formatted = shearrev::calibration::format_profile(*profile);
  if (!formatted) std::abort();  // a parsed profile always validates
  auto again = shearrev::calibration::parse_profile(*formatted, "fuzz-again.toml");
  if (!again) std::abort();
  if (again->torque.gain_N_m_per_V != profile->torque.gain_N_m_per_V ||
      again->name != profile->name || again->derived_from != profile->derived_from ||
      again->direct != profile->direct || again->time_column != profile->time_column) {
    std::abort();
  }
  return 0;
}
