// PLACEHOLDER: replaced by the real implementation.
#include "io/readers.hpp"
namespace shearrev::io {
Expected<Dataset> parse_lvm(std::string_view, std::string_view, const ReadOptions&) {return make_error(ErrorCode::kUnsupported, "lvm reader not built yet");}
Expected<Dataset> read_lvm(const std::filesystem::path&, const ReadOptions&) {return make_error(ErrorCode::kUnsupported, "lvm reader not built yet");}
}  // namespace shearrev::io
