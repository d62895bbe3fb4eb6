// OUT/<stem>/hypotheses.json (recognition/hypotheses_file.h).
#include "fuzz_target.h"
#include "recognition/hypotheses_file.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  ReadHypothesesFile(WriteInput("p/hypotheses.json", data, size));
}

}  // namespace defrecon::fuzz
