// .feat feature files (features/feature_file.h).
#include "features/feature_file.h"
#include "fuzz_target.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  ReadFeatureFile(WriteInput("features.feat", data, size));
}

}  // namespace defrecon::fuzz
