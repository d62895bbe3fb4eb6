#pragma once

#include <cstddef>
#include <string>

#include "geometry/mesh.h"

namespace defrecon {

// Standard base64 (RFC 4648, with padding).
std::string Base64(const void* data, size_t size);

// A mesh as a classic script for the report's viewer (lib/report/web/viewer.js), which
// file:// pages can load where fetch() is refused: it sets DEFRECON_MESHES[id] to
//   {vertices: n, positions: <Float32 x y z, camera frame, mm>, indices: <Uint16 or Uint32>,
//    index_bytes: 2 | 4, quality: <Uint8, 255 = 1> | null}
// the arrays little-endian in base64, about a third of the PLY's size.
std::string MeshScript(const std::string& id, const TriMesh& mesh);

}  // namespace defrecon
