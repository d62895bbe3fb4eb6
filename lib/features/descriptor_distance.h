#pragma once

#include <cstdint>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "features/features.h"

namespace defrecon {

// Squared L2 distance of two byte descriptors, exact in 32 bits (128 * 255^2 < 2^24).
inline uint32_t SquaredDistance(const uint8_t* a, const uint8_t* b) {
#if defined(__SSE2__)
  // 16 bytes a step: widen to 16 bits, subtract, multiply-add pairs into 32-bit sums.
  const __m128i zero = _mm_setzero_si128();
  __m128i sum = _mm_setzero_si128();
  for (int c = 0; c < kDescriptorDim; c += 16) {
    const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + c));
    const __m128i y = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + c));
    const __m128i lo = _mm_sub_epi16(_mm_unpacklo_epi8(x, zero), _mm_unpacklo_epi8(y, zero));
    const __m128i hi = _mm_sub_epi16(_mm_unpackhi_epi8(x, zero), _mm_unpackhi_epi8(y, zero));
    sum = _mm_add_epi32(sum, _mm_add_epi32(_mm_madd_epi16(lo, lo), _mm_madd_epi16(hi, hi)));
  }
  sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(1, 0, 3, 2)));
  sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(2, 3, 0, 1)));
  return static_cast<uint32_t>(_mm_cvtsi128_si32(sum));
#else
  uint32_t sum = 0;
  for (int c = 0; c < kDescriptorDim; ++c) {
    const int d = static_cast<int>(a[c]) - static_cast<int>(b[c]);
    sum += static_cast<uint32_t>(d * d);
  }
  return sum;
#endif
}

}  // namespace defrecon
