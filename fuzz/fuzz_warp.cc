// OUT/<stem>/warps/<name>.json (warp/warp_file.h).
#include "fuzz_target.h"
#include "warp/warp_file.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  ReadWarpFile(WriteInput("p/warps/box.json", data, size));
}

}  // namespace defrecon::fuzz
