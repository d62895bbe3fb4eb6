#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/flann.hpp>
#include <vector>

#include "features/features.h"

namespace defrecon {

// A putative match: a photo feature and its nearest template feature.
struct FeatureMatch {
  int query = -1;   // photo feature index
  int object = -1;  // template feature index
  float distance = 0;
};

struct MatchOptions {
  double ratio = 0.8;  // Lowe's test: nearest / second nearest distance
  int trees = 4;       // randomized kd-trees
  // Leaves visited per query; the cost is linear in it (bench_warp). 8 instead of 32 kept
  // graf3's transfer error (595 of 693 inliers) but lost a magazine in sample_data/eval and
  // raised two developable RMSEs from 0.95-1.0% to 1.25-1.5%: the inliers matter downstream.
  int checks = 32;
};

// FLANN randomized kd-trees over one object's descriptors, built once and reused for every
// photo. The build is seeded, so the index (and every match) is the same on every run;
// searching it concurrently is safe.
class DescriptorIndex {
 public:
  DescriptorIndex(const Descriptors& object_descriptors, const MatchOptions& options);
  // Photo features -> template features passing the ratio test, one match per template
  // feature (the closest photo feature), ordered by query index.
  std::vector<FeatureMatch> Match(const Descriptors& query) const;
  size_t size() const { return static_cast<size_t>(data_.rows); }

 private:
  MatchOptions options_;
  cv::Mat data_;  // float copy the index points into
  std::unique_ptr<cv::flann::Index> index_;
};

}  // namespace defrecon
