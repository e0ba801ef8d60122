// libFuzzer target: result files read back (lib/results). Any bytes as a reversal summary.json:
// an error or a value, never a crash, a hang or an exception; the provenance options read back
// when present.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "results/reversal_run.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto summary = shearrev::results::parse_reversal_summary(text, "fuzz/summary.json");
  if (summary && summary->options_json) {
    (void)shearrev::results::reversal_options_from_json(*summary->options_json);
  }
  return 0;
}
