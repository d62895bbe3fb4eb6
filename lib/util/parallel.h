#pragma once

#include <tbb/global_control.h>

#include <memory>

namespace defrecon {

// Caps TBB's worker count for the life of the object; 0 keeps TBB's default (all cores).
// Results never depend on it: parallel loops write to per-item slots, and every random
// generator is seeded from the item, not from the thread.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads) {
    if (threads > 0) {
      control_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                       static_cast<size_t>(threads));
    }
  }

 private:
  std::unique_ptr<tbb::global_control> control_;
};

}  // namespace defrecon
