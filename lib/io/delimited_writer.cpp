// PLACEHOLDER: replaced by the real implementation.
#include "io/readers.hpp"
namespace shearrev::io {
Status write_delimited(const Dataset&, const std::filesystem::path&, const DelimitedWriteOptions&, std::size_t) {return make_error(ErrorCode::kUnsupported, "csv writer not built yet");}
Status write_lvm(const Dataset&, const std::filesystem::path&) {return make_error(ErrorCode::kUnsupported, "lvm writer not built yet");}
}  // namespace shearrev::io
