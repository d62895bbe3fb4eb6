// A result folder OUT/<stem>/ (results/result_file.h). The input is its result.json; the
// meshes it names are there for the sample objects' names (<name>.ply, one valid triangle,
// written once), so that results naming them pass ReadResultFolder's check that they exist.
#include "fuzz_target.h"
#include "results/result_file.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  static const bool meshes = [] {
    for (const char* name : {"box", "graffiti", "sudoku", "pillow", "poster", "leaflet",
                             "magazine", "cushion", "card", "grid"})
      WriteInput(std::string("p/") + name + ".ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nproperty float u\nproperty float v\nelement face 1\n"
                 "property list uchar int vertex_indices\nend_header\n"
                 "0 0 500 0 0\n10 0 500 10 0\n0 10 500 0 10\n3 0 1 2\n");
    return true;
  }();
  (void)meshes;
  WriteInput(std::string("p/") + kResultFile, data, size);
  ReadResultFolder(ScratchDir() / "p");
}

}  // namespace defrecon::fuzz
