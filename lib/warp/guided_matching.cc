#include "warp/guided_matching.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "features/descriptor_distance.h"
#include "util/option_check.h"

namespace defrecon {

void GuidedMatchOptions::Check() const {
  const char* where = "GuidedMatchOptions";
  CheckPositive(where, "radius_px", radius_px);
  CheckInRange(where, "ratio", ratio, 0, 1);
  CheckInRange(where, "distance_quantile", distance_quantile, 0, 1);
  CheckPositive(where, "max_residual_px", max_residual_px);
}

std::vector<WarpMatch> GuidedMatches(const TpsWarp& warp, const std::vector<Eigen::Vector2d>& uv,
                                     const Descriptors& template_descriptors,
                                     const std::vector<Eigen::Vector2d>& px,
                                     const Descriptors& photo_descriptors,
                                     const std::vector<WarpMatch>& inliers,
                                     const GuidedMatchOptions& options) {
  options.Check();
  std::vector<WarpMatch> out;
  if (!options.enabled || inliers.empty() || warp.empty()) return out;
  std::vector<char> template_used(uv.size(), 0), photo_used(px.size(), 0);
  std::vector<uint32_t> inlier_distances;
  for (const WarpMatch& m : inliers) {
    if (m.object_feature < 0 || m.object_feature >= static_cast<int>(uv.size()) ||
        m.query_feature < 0 || m.query_feature >= static_cast<int>(px.size()))
      continue;
    template_used[m.object_feature] = photo_used[m.query_feature] = 1;
    inlier_distances.push_back(SquaredDistance(template_descriptors.row(m.object_feature).data(),
                                               photo_descriptors.row(m.query_feature).data()));
  }
  if (inlier_distances.empty()) return out;
  const size_t q =
      std::min(inlier_distances.size() - 1,
               static_cast<size_t>(options.distance_quantile * inlier_distances.size()));
  std::nth_element(inlier_distances.begin(), inlier_distances.begin() + q, inlier_distances.end());
  const uint32_t max_distance = inlier_distances[q];

  // Photo features bucketed by cells of the window's size: a window of twice the radius
  // spans at most 5 x 5 cells.
  const double cell = options.radius_px;
  // Cells of positions off the photo are negative: combined as unsigned (a negative left
  // shift is undefined).
  const auto key = [](long x, long y) {
    return (static_cast<uint64_t>(x) << 32) ^ static_cast<uint64_t>(static_cast<uint32_t>(y));
  };
  std::unordered_map<uint64_t, std::vector<int>> grid;
  for (size_t i = 0; i < px.size(); ++i)
    if (!photo_used[i])
      grid[key(std::lround(std::floor(px[i].x() / cell)),
               std::lround(std::floor(px[i].y() / cell)))]
          .push_back(static_cast<int>(i));

  struct Candidate {
    int object_feature, query_feature;
    uint32_t distance;
  };
  std::vector<Candidate> candidates;
  const double r2 = options.radius_px * options.radius_px, wide2 = 4 * r2;
  for (size_t t = 0; t < uv.size(); ++t) {
    if (template_used[t]) continue;
    const Eigen::Vector2d at = warp(uv[t]);
    if (!at.allFinite()) continue;
    const long cx = std::lround(std::floor(at.x() / cell)),
               cy = std::lround(std::floor(at.y() / cell));
    uint32_t best = std::numeric_limits<uint32_t>::max(), second = best;
    int best_i = -1;
    for (long dx = -2; dx <= 2; ++dx)
      for (long dy = -2; dy <= 2; ++dy) {
        const auto it = grid.find(key(cx + dx, cy + dy));
        if (it == grid.end()) continue;
        for (int i : it->second) {
          const double d2 = (px[static_cast<size_t>(i)] - at).squaredNorm();
          if (d2 > wide2) continue;
          const uint32_t d =
              SquaredDistance(template_descriptors.row(static_cast<Eigen::Index>(t)).data(),
                              photo_descriptors.row(i).data());
          // The nearest must lie in the window; the second may lie anywhere within twice it.
          if (d < best && d2 <= r2) {
            second = std::min(second, best);
            best = d;
            best_i = i;
          } else {
            second = std::min(second, d);
          }
        }
      }
    if (best_i < 0 || best > max_distance) continue;
    // Distances are squared: the ratio of distances is the root of theirs.
    if (second != std::numeric_limits<uint32_t>::max() &&
        static_cast<double>(best) > options.ratio * options.ratio * static_cast<double>(second))
      continue;
    candidates.push_back({static_cast<int>(t), best_i, best});
  }
  // One template feature per photo feature: the closest descriptor keeps it.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.object_feature < b.object_feature;
  });
  for (const Candidate& c : candidates) {
    if (photo_used[static_cast<size_t>(c.query_feature)]) continue;
    photo_used[static_cast<size_t>(c.query_feature)] = 1;
    WarpMatch m;
    m.object_feature = c.object_feature;
    m.query_feature = c.query_feature;
    m.uv = uv[static_cast<size_t>(c.object_feature)];
    m.px_undistorted = px[static_cast<size_t>(c.query_feature)];
    m.residual_px = (warp(m.uv) - m.px_undistorted).norm();
    out.push_back(m);
  }
  std::sort(out.begin(), out.end(), [](const WarpMatch& a, const WarpMatch& b) {
    return a.query_feature < b.query_feature;
  });
  return out;
}

}  // namespace defrecon
