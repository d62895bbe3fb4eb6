// object.json (objects/manifest.h). The input is the object.json of a folder that also holds
// the images the sample objects' manifests name (empty files, written once), so that those
// manifests pass ReadManifest's last check, that their images exist.
#include "fuzz_target.h"
#include "objects/manifest.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  static const bool images = [] {
    for (const char* image : {"box.png", "graf1.png", "sudoku.png", "poster.jpg", "leaflet.jpg",
                              "magazine.jpg"})
      WriteInput(std::string("object/") + image, "");
    for (int v = 0; v < 14; ++v)
      WriteInput("object/view_" + std::string(v < 10 ? "0" : "") + std::to_string(v) + ".jpg", "");
    return true;
  }();
  (void)images;
  ReadManifest(WriteInput("object/object.json", data, size));
}

}  // namespace defrecon::fuzz
