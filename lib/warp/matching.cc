#include "warp/matching.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"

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

DescriptorIndex::DescriptorIndex(const Descriptors& object_descriptors, const MatchOptions& options)
    : options_(options), data_(ToFloat(object_descriptors)) {
  if (data_.rows < 2) Fail("DescriptorIndex", "descriptors", "expected at least 2 features");
  // FLANN draws its split dimensions from OpenCV's per-thread generator: seed it for the
  // build (and restore it), so the trees are the same on every run whatever the thread.
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(0x5eed);
  index_ = std::make_unique<cv::flann::Index>(data_, cv::flann::KDTreeIndexParams(options_.trees),
                                              cvflann::FLANN_DIST_L2);
  cv::theRNG() = saved;
}

std::vector<FeatureMatch> DescriptorIndex::Match(const Descriptors& query) const {
  std::vector<FeatureMatch> matches;
  if (query.rows() == 0) return matches;
  const cv::Mat q = ToFloat(query);
  cv::Mat indices(q.rows, 2, CV_32S), dists(q.rows, 2, CV_32F);
  // Searching allocates only per-call (and per-thread pooled) state, so it is safe
  // concurrently; cv::flann::Index just does not say so in its signature.
  index_->knnSearch(q, indices, dists, 2, cv::flann::SearchParams(options_.checks));
  const float ratio2 = static_cast<float>(options_.ratio * options_.ratio);  // squared L2
  std::vector<int> best_for_object(data_.rows, -1);
  for (int i = 0; i < q.rows; ++i) {
    const int j = indices.at<int>(i, 0);
    const float d0 = dists.at<float>(i, 0), d1 = dists.at<float>(i, 1);
    if (j < 0 || indices.at<int>(i, 1) < 0 || !(d0 < ratio2 * d1)) continue;
    const int prev = best_for_object[j];
    if (prev < 0 || d0 < matches[prev].distance) {
      if (prev < 0) {
        best_for_object[j] = static_cast<int>(matches.size());
        matches.push_back({i, j, d0});
      } else {
        matches[prev] = {i, j, d0};
      }
    }
  }
  std::sort(matches.begin(), matches.end(),
            [](const FeatureMatch& a, const FeatureMatch& b) { return a.query < b.query; });
  for (auto& m : matches) m.distance = std::sqrt(m.distance);
  return matches;
}

}  // namespace defrecon
