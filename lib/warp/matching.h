#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/flann.hpp>
#include <vector>

#include "features/descriptor_forest.h"
#include "features/features.h"

namespace defrecon {

// A putative match: a photo feature and its nearest template feature.
struct FeatureMatch {
  int query = -1;   // photo feature index
  int object = -1;  // template feature index
  float distance = 0;
};

// Approximate nearest-neighbour search over an object's descriptors.
enum class NeighbourSearch {
  kForest,  // DescriptorForest: FLANN's kd-forest with SIMD leaves, ~4x faster at about equal
            // recall
  kFlann,   // OpenCV's FLANN randomized kd-trees, the reference implementation
};

struct MatchOptions {
  double ratio = 0.8;  // Lowe's test: nearest / second nearest distance
  NeighbourSearch search = NeighbourSearch::kForest;
  int trees = 4;                     // randomized kd-trees
  int leaf_size = kDefaultLeafSize;  // descriptors a forest leaf holds (kForest)
  // Descriptors compared per query; the cost is linear in it. The inliers matter downstream
  // (too few checks lose objects and raise RMSEs in make eval); 128 in the forest recalls
  // about as many of the exhaustive search's ratio-test matches as FLANN at 32, for less time
  // (bench_warp prints both).
  int checks = 128;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// One object's descriptors indexed for approximate nearest neighbours, built once and reused
// for every photo. The build is seeded, so the index (and every match) is the same on every
// run; searching it concurrently is safe.
class DescriptorIndex {
 public:
  DescriptorIndex(const Descriptors& object_descriptors, const MatchOptions& options);
  // Photo features -> template features passing the ratio test, one match per template
  // feature (the closest photo feature), ordered by query index.
  std::vector<FeatureMatch> Match(const Descriptors& query) const;
  size_t size() const { return size_; }

 private:
  std::vector<Nearest2> SearchFlann(const Descriptors& query) const;

  MatchOptions options_;
  size_t size_ = 0;
  std::unique_ptr<DescriptorForest> forest_;
  cv::Mat data_;  // kFlann: float copy the index points into
  std::unique_ptr<cv::flann::Index> flann_;
};

}  // namespace defrecon
