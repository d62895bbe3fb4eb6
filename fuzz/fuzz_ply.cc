// PLY meshes, ASCII or binary (geometry/mesh_io.h).
#include "fuzz_target.h"
#include "geometry/mesh_io.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) { ReadPly(WriteInput("mesh.ply", data, size)); }

}  // namespace defrecon::fuzz
