#pragma once

#include <cstdint>

#include "features/features.h"

namespace defrecon {

// Squared L2 distance of two byte descriptors, exact in 32 bits (128 * 255^2 < 2^24). A plain
// loop: the compiler vectorizes it for whatever target it is compiled for, or cloned for
// (DescriptorForest::Search); at the x86-64 baseline it is as fast as hand-written SSE2.
[[gnu::always_inline]] inline uint32_t SquaredDistance(const uint8_t* a, const uint8_t* b) {
  uint32_t sum = 0;
  for (int c = 0; c < kDescriptorDim; ++c) {
    const int d = static_cast<int>(a[c]) - static_cast<int>(b[c]);
    sum += static_cast<uint32_t>(d * d);
  }
  return sum;
}

}  // namespace defrecon
