// PLACEHOLDER: replaced by the real implementation.
#include "io/readers.hpp"
namespace shearrev::io {
Status write_tdms(const Dataset&, const std::filesystem::path&, const TdmsWriteOptions&) {return make_error(ErrorCode::kUnsupported, "tdms writer not built yet");}
}  // namespace shearrev::io
