// PLACEHOLDER: replaced by the real implementation.
#include "io/readers.hpp"
namespace shearrev::io {
Expected<Dataset> read_hdf5(const std::filesystem::path&, const ReadOptions&) {return make_error(ErrorCode::kUnsupported, "hdf5 not built yet");}
Status write_hdf5(const Dataset&, const std::filesystem::path&) {return make_error(ErrorCode::kUnsupported, "hdf5 not built yet");}
}  // namespace shearrev::io
