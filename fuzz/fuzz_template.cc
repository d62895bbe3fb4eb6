// A template folder WORK/<name>/ (objects/template_files.h). The input is its template.json,
// the one file ReadTemplateDescription reads (the files it names are read by their own
// readers: fuzz_features, fuzz_image, fuzz_ply).
#include "fuzz_target.h"
#include "objects/template_files.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  WriteInput("box/template.json", data, size);
  ReadTemplateDescription(ScratchDir() / "box");
}

}  // namespace defrecon::fuzz
