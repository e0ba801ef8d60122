// libFuzzer target: parse_tdms must return a Dataset or an Error for any byte string, never
// crash, hang, throw or allocate without bound. Seed it with shared/data/formats/tdms/*.tdms
// and files written by write_tdms.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  // Decode everything, then only metadata, then one channel: three different code paths.
  (void)shearrev::io::parse_tdms(bytes, "fuzz.tdms");
  (void)shearrev::io::parse_tdms(bytes, "fuzz.tdms", shearrev::ReadOptions{.metadata_only = true});
  (void)shearrev::io::parse_tdms(bytes, "fuzz.tdms", shearrev::ReadOptions{.channels = {"a"}});
  return 0;
}
