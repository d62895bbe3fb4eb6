#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "features/features.h"

namespace defrecon {

// Matches of every pair of an object's views, made here rather than by COLMAP's matcher:
// COLMAP 3.8's CPU matcher gave slightly different matches from run to run (even on one
// thread), and the template with them; these are the same on every run and whatever the thread count (a
// forest per view built from a fixed seed, pairs independent). COLMAP then only verifies
// them geometrically (it skips matching a pair whose matches are in its database).
struct ViewMatchOptions {
  double max_ratio = 0.8;   // nearest over second nearest distance (COLMAP's default)
  double max_angle = 0.7;   // radians between the descriptors (COLMAP's max_distance)
  bool cross_check = true;  // mutual nearest neighbours only (COLMAP's default)
  int checks = 512;         // descriptors a search examines (DescriptorForest)
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct ViewPairMatches {
  int view1 = 0, view2 = 0;                            // view1 < view2
  std::vector<std::pair<uint32_t, uint32_t>> matches;  // feature of view1, feature of view2
};

// Every pair (i < j) of `views` with at least one match, in (i, j) order.
std::vector<ViewPairMatches> MatchViewsExhaustively(const std::vector<Features>& views,
                                                    const ViewMatchOptions& options);

}  // namespace defrecon
