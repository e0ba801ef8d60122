#pragma once
// The single source of the shearrev version: CMakeLists.txt reads it from this line.
namespace shearrev {
inline constexpr const char* kVersion = "0.1.0";
}  // namespace shearrev
