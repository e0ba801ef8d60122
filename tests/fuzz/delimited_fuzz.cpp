// libFuzzer target: parse_delimited must return a value or an Error for any bytes, never crash,
// hang or allocate without bound. Run: fuzz_delimited -max_total_time=20 <corpus dirs>.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)shearrev::io::parse_delimited(bytes, "fuzz.csv");
  // The channel-selection and metadata-only paths skip conversion; exercise them too.
  const shearrev::ReadOptions some{.channels = {"time", "b"}};
  (void)shearrev::io::parse_delimited(bytes, "fuzz.csv", some);
  return 0;
}
