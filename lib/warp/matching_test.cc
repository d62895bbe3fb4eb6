#include "warp/matching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>

#include "clustered_descriptors.h"

namespace defrecon {
namespace {

// SIFT-like object descriptors around cluster centres, and a photo holding noisy copies of a
// third of them among unrelated features.
struct Scene {
  Descriptors object, photo;
  std::map<int, int> truth;  // photo row -> object row
};

Scene MakeScene(uint32_t seed) {
  std::mt19937 rng(seed);
  Scene s;
  s.object = ClusteredDescriptors(3000, 400, 14, rng);
  s.photo = ClusteredDescriptors(2000, 400, 14, rng);
  for (int r = 0; r < 2000; r += 3) {
    const int o = (r * 7) % 3000;
    CopyWithNoise(s.object.row(o).data(), 9, rng, s.photo.row(r).data());
    s.truth[r] = o;
  }
  return s;
}

int TrueMatches(const std::vector<FeatureMatch>& matches, const Scene& s) {
  int n = 0;
  for (const FeatureMatch& m : matches) {
    const auto it = s.truth.find(m.query);
    n += it != s.truth.end() && it->second == m.object;
  }
  return n;
}

TEST(DescriptorIndex, ForestFindsAboutAsManyTrueMatchesAsFlann) {
  const Scene s = MakeScene(11);
  MatchOptions forest_options, flann_options;
  flann_options.search = NeighbourSearch::kFlann;
  flann_options.checks = 32;  // the budget detect-warp used with FLANN
  const std::vector<FeatureMatch> forest = DescriptorIndex(s.object, forest_options).Match(s.photo);
  const std::vector<FeatureMatch> flann = DescriptorIndex(s.object, flann_options).Match(s.photo);
  const int forest_true = TrueMatches(forest, s), flann_true = TrueMatches(flann, s);
  // Within 1% of FLANN (at 16 checks the forest finds 2% fewer here).
  EXPECT_GE(forest_true, 0.99 * flann_true);
  EXPECT_GE(forest_true, 0.95 * static_cast<double>(s.truth.size()));
  // Matches are ordered by photo feature, one per template feature, with true distances.
  std::vector<int> objects;
  for (size_t i = 0; i < forest.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(forest[i - 1].query, forest[i].query);
    }
    objects.push_back(forest[i].object);
    const auto a = s.photo.row(forest[i].query).cast<float>();
    const auto b = s.object.row(forest[i].object).cast<float>();
    EXPECT_NEAR(forest[i].distance, (a - b).norm(), 1e-3);
  }
  std::sort(objects.begin(), objects.end());
  EXPECT_EQ(std::adjacent_find(objects.begin(), objects.end()), objects.end());
}

TEST(DescriptorIndex, BothSearchesRefuseTooFewFeatures) {
  const Descriptors one(1, kDescriptorDim);
  MatchOptions o;
  EXPECT_THROW(DescriptorIndex(one, o), std::exception);
  o.search = NeighbourSearch::kFlann;
  EXPECT_THROW(DescriptorIndex(one, o), std::exception);
}

}  // namespace
}  // namespace defrecon
