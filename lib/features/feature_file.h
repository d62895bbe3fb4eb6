#pragma once

#include <filesystem>

#include "features/features.h"

namespace defrecon {

// The project's binary feature file (.feat), little-endian:
//   char[8] "DRFEAT\0\0" | uint32 version (1) | uint32 count | uint32 width | uint32 height
//   | uint32 descriptor_dim (128) | count x float32[4] (x, y, scale, orientation)
//   | count x uint8[128]
inline constexpr uint32_t kFeatureFileVersion = 1;

void WriteFeatureFile(const std::filesystem::path& path, const Features& features);
Features ReadFeatureFile(const std::filesystem::path& path);

}  // namespace defrecon
