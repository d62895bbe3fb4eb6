#pragma once

#include <algorithm>
#include <random>

#include "features/features.h"

namespace defrecon {

// SIFT-like byte descriptors: `rows` draws scattered by `spread` (per dimension) around
// `clusters` random centres, all from `rng`.
inline Descriptors ClusteredDescriptors(int rows, int clusters, double spread, std::mt19937& rng) {
  std::uniform_int_distribution<int> byte(0, 120);
  std::normal_distribution<double> noise(0, spread);
  Descriptors centres(clusters, kDescriptorDim), d(rows, kDescriptorDim);
  for (int r = 0; r < clusters; ++r)
    for (int c = 0; c < kDescriptorDim; ++c) centres(r, c) = static_cast<uint8_t>(byte(rng));
  std::uniform_int_distribution<int> pick(0, clusters - 1);
  for (int r = 0; r < rows; ++r) {
    const int k = pick(rng);
    for (int c = 0; c < kDescriptorDim; ++c)
      d(r, c) = static_cast<uint8_t>(std::clamp(centres(k, c) + noise(rng), 0.0, 255.0));
  }
  return d;
}

// `copy` with Gaussian noise of `sigma` added to every byte.
inline void CopyWithNoise(const uint8_t* copy, double sigma, std::mt19937& rng, uint8_t* out) {
  std::normal_distribution<double> noise(0, sigma);
  for (int c = 0; c < kDescriptorDim; ++c)
    out[c] = static_cast<uint8_t>(std::clamp(copy[c] + noise(rng), 0.0, 255.0));
}

}  // namespace defrecon
