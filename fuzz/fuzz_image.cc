// Photos, textures and template images: JPEG, PNG, TIFF (imageio/image_io.h), each input read
// in colour, then in grey.
#include "fuzz_target.h"
#include "imageio/image_io.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = WriteInput("photo.jpg", data, size);
  ReadImage(path, false);
  ReadImage(path, true);
}

}  // namespace defrecon::fuzz
