// libFuzzer target: the instrument-export readers (TRIOS, RheoCompass, RepTate) must return a
// value or an Error for any bytes, never crash, hang or allocate without bound. Every input goes
// through all three, so one corpus of real files (shared/data/formats/trios, antonpaar, and
// tests/fixtures/reptate) exercises them all. Run: fuzz_vendor -max_total_time=60 <corpus dirs>.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  (void)shearrev::io::parse_trios(all, "fuzz.txt");
  (void)shearrev::io::parse_rheocompass(all, "fuzz.txt");
  (void)shearrev::io::parse_reptate(all, "fuzz.tts");
  // The channel-selection and metadata-only paths.
  const shearrev::ReadOptions some{.channels = {"Viscosity", "Torque", "w"}};
  const shearrev::ReadOptions metadata{.metadata_only = true};
  (void)shearrev::io::parse_rheocompass(all, "fuzz.txt", some);
  (void)shearrev::io::parse_trios(all, "fuzz.txt", metadata);
  (void)shearrev::io::parse_reptate(all, "fuzz.tts", some);
  return 0;
}
