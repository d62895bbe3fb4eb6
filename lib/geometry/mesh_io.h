#pragma once

#include <filesystem>
#include <string>

#include "geometry/mesh.h"

namespace defrecon {

// The one PLY format of the project: ASCII, vertex properties `x y z u v [quality]` (float), faces
// as `vertex_indices` (the result contract, schemas/result.schema.json). Written atomically.
void WritePly(const std::filesystem::path& path, const TriMesh& mesh);

// Reads PLY files with float/double vertex x y z (u v optional) and triangle faces, ASCII or
// binary little-endian. Fails naming the file and what was unexpected.
TriMesh ReadPly(const std::filesystem::path& path);

// Wavefront OBJ with texture coordinates from uv mapped to [0,1] over (uv_width, uv_height),
// and a material file pointing at `texture_file` (relative to the OBJ) when it is non-empty.
void WriteObj(const std::filesystem::path& path, const TriMesh& mesh, double uv_width,
              double uv_height, const std::string& texture_file);

}  // namespace defrecon
