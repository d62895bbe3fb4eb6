#include "warp/matching.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {
namespace {

cv::Mat ToFloat(const Descriptors& d) {
  cv::Mat m(static_cast<int>(d.rows()), kDescriptorDim, CV_32F);
  for (int r = 0; r < m.rows; ++r) {
    float* row = m.ptr<float>(r);
    for (int c = 0; c < kDescriptorDim; ++c) row[c] = d(r, c);
  }
  return m;
}

}  // namespace

void MatchOptions::Check() const {
  CheckOption(ratio > 0 && ratio <= 1, "MatchOptions", "ratio", "a number in (0, 1]", ratio);
  CheckAtLeast("MatchOptions", "trees", trees, 1);
  CheckAtLeast("MatchOptions", "leaf_size", leaf_size, 1);
  CheckAtLeast("MatchOptions", "checks", checks, 1);
}

DescriptorIndex::DescriptorIndex(const Descriptors& object_descriptors, const MatchOptions& options)
    : options_(options), size_(static_cast<size_t>(object_descriptors.rows())) {
  options.Check();
  if (size_ < 2) Fail("DescriptorIndex", "descriptors", "expected at least 2 features");
  if (options.search == NeighbourSearch::kForest) {
    ForestOptions fo;
    fo.trees = options.trees;
    fo.leaf_size = options.leaf_size;
    forest_ = std::make_unique<DescriptorForest>(object_descriptors, fo);
    return;
  }
  data_ = ToFloat(object_descriptors);
  // FLANN draws its split dimensions from OpenCV's per-thread generator: seed it for the
  // build (and restore it), so the trees are the same on every run whatever the thread.
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(0x5eed);
  flann_ = std::make_unique<cv::flann::Index>(data_, cv::flann::KDTreeIndexParams(options_.trees),
                                              cvflann::FLANN_DIST_L2);
  cv::theRNG() = saved;
}

std::vector<Nearest2> DescriptorIndex::SearchFlann(const Descriptors& query) const {
  const cv::Mat q = ToFloat(query);
  cv::Mat indices(q.rows, 2, CV_32S), dists(q.rows, 2, CV_32F);
  // Searching allocates only per-call (and per-thread pooled) state, so it is safe
  // concurrently; cv::flann::Index just does not say so in its signature.
  flann_->knnSearch(q, indices, dists, 2, cv::flann::SearchParams(options_.checks));
  std::vector<Nearest2> found(static_cast<size_t>(q.rows));
  for (int i = 0; i < q.rows; ++i) {
    Nearest2& n = found[static_cast<size_t>(i)];
    n.first = indices.at<int>(i, 0);
    n.second = indices.at<int>(i, 1);
    // Squared distances of byte vectors: integers, exact in float.
    n.first_distance = static_cast<uint32_t>(std::lround(dists.at<float>(i, 0)));
    n.second_distance = static_cast<uint32_t>(std::lround(dists.at<float>(i, 1)));
  }
  return found;
}

std::vector<FeatureMatch> DescriptorIndex::Match(const Descriptors& query) const {
  std::vector<FeatureMatch> matches;
  if (query.rows() == 0) return matches;
  const std::vector<Nearest2> found =
      forest_ ? forest_->Search(query, options_.checks) : SearchFlann(query);
  const double ratio2 = options_.ratio * options_.ratio;  // squared L2
  std::vector<int> best_for_object(size_, -1);
  for (size_t i = 0; i < found.size(); ++i) {
    const Nearest2& n = found[i];
    if (n.first < 0 || n.second < 0 || !(n.first_distance < ratio2 * n.second_distance)) continue;
    const float d = static_cast<float>(n.first_distance);
    int& prev = best_for_object[static_cast<size_t>(n.first)];
    if (prev < 0) {
      prev = static_cast<int>(matches.size());
      matches.push_back({static_cast<int>(i), n.first, d});
    } else if (d < matches[static_cast<size_t>(prev)].distance) {
      matches[static_cast<size_t>(prev)] = {static_cast<int>(i), n.first, d};
    }
  }
  std::sort(matches.begin(), matches.end(),
            [](const FeatureMatch& a, const FeatureMatch& b) { return a.query < b.query; });
  for (auto& m : matches) m.distance = std::sqrt(m.distance);
  return matches;
}

}  // namespace defrecon
