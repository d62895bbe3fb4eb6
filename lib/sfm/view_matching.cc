#include "sfm/view_matching.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "features/descriptor_forest.h"
#include "util/option_check.h"

namespace defrecon {

void ViewMatchOptions::Check() const {
  const char* where = "ViewMatchOptions";
  CheckInRange(where, "max_ratio", max_ratio, 0, 1);
  CheckInRange(where, "max_angle", max_angle, 0, 3.14159265358979323846);
  CheckAtLeast(where, "checks", checks, 1);
}

namespace {

// The angle between two byte descriptors.
double Angle(const uint8_t* a, const uint8_t* b) {
  double ab = 0, aa = 0, bb = 0;
  for (int c = 0; c < kDescriptorDim; ++c) {
    ab += static_cast<double>(a[c]) * b[c];
    aa += static_cast<double>(a[c]) * a[c];
    bb += static_cast<double>(b[c]) * b[c];
  }
  if (!(aa > 0 && bb > 0)) return 3.14159265358979323846;
  return std::acos(std::clamp(ab / std::sqrt(aa * bb), -1.0, 1.0));
}

// Nearest neighbours that pass the ratio test (squared distances, so the ratio squared).
std::vector<int> RatioNearest(const std::vector<Nearest2>& nearest, double max_ratio) {
  std::vector<int> out(nearest.size(), -1);
  const double r2 = max_ratio * max_ratio;
  for (size_t i = 0; i < nearest.size(); ++i) {
    const Nearest2& n = nearest[i];
    if (n.first < 0) continue;
    if (n.second >= 0 && !(n.first_distance < r2 * n.second_distance)) continue;
    out[i] = n.first;
  }
  return out;
}

}  // namespace

std::vector<ViewPairMatches> MatchViewsExhaustively(const std::vector<Features>& views,
                                                    const ViewMatchOptions& o) {
  o.Check();
  const size_t n = views.size();
  std::vector<std::unique_ptr<DescriptorForest>> forests(n);
  tbb::parallel_for(size_t{0}, n, [&](size_t i) {
    if (views[i].size() > 0)
      forests[i] = std::make_unique<DescriptorForest>(views[i].descriptors, ForestOptions{});
  });
  std::vector<std::pair<int, int>> pairs;
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      if (forests[i] && forests[j]) pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
  std::vector<ViewPairMatches> matched(pairs.size());
  tbb::parallel_for(size_t{0}, pairs.size(), [&](size_t p) {
    const auto [i, j] = pairs[p];
    const Descriptors& a = views[i].descriptors;
    const Descriptors& b = views[j].descriptors;
    const std::vector<int> forward = RatioNearest(forests[j]->Search(a, o.checks), o.max_ratio);
    std::vector<int> backward;
    if (o.cross_check) backward = RatioNearest(forests[i]->Search(b, o.checks), o.max_ratio);
    ViewPairMatches& m = matched[p];
    m.view1 = i;
    m.view2 = j;
    for (size_t k = 0; k < forward.size(); ++k) {
      const int l = forward[k];
      if (l < 0 || (o.cross_check && backward[l] != static_cast<int>(k))) continue;
      if (Angle(a.row(k).data(), b.row(l).data()) > o.max_angle) continue;
      m.matches.emplace_back(static_cast<uint32_t>(k), static_cast<uint32_t>(l));
    }
  });
  std::vector<ViewPairMatches> out;
  for (ViewPairMatches& m : matched)
    if (!m.matches.empty()) out.push_back(std::move(m));
  return out;
}

}  // namespace defrecon
