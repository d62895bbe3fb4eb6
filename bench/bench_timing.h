#pragma once

#include <algorithm>
#include <chrono>
#include <vector>

namespace defrecon {

// Median wall time of `repeats` runs of f, in milliseconds: robust to a busy machine's spikes.
template <typename F>
double MedianMs(int repeats, F&& f) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

}  // namespace defrecon
