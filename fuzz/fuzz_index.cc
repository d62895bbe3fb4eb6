// The recognition index file <db>.rindex (recognition/index_file.h), mapped whole and through
// the stamp-only read of its header.
#include "fuzz_target.h"
#include "recognition/index_file.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = WriteInput("objects.db.rindex", data, size);
  ReadIndexFileStamp(path);
  ReadIndexFile(path);
}

}  // namespace defrecon::fuzz
