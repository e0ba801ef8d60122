// libFuzzer target: parse_lvm must return a value or an Error for any bytes, never crash, hang
// or allocate without bound. Run: fuzz_lvm -max_total_time=20 <corpus dirs>.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)shearrev::io::parse_lvm(bytes, "fuzz.lvm");
  const shearrev::ReadOptions metadata{.metadata_only = true};
  (void)shearrev::io::parse_lvm(bytes, "fuzz.lvm", metadata);
  return 0;
}
