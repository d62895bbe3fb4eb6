#include "warp/guided_matching.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "clustered_descriptors.h"
#include "option_checks.h"

namespace defrecon {
namespace {

// A 200 x 150 mm template seen through a known warp (2.5 px per mm, shifted so that part of
// it falls off the photo, at negative pixels, as a warp's predictions may): its features
// are in the photo 1.5 px from W(uv) with noisy copies of their descriptors, and decoys (other
// descriptors) sit right at W(uv), closer than them; a third were matched by the first pass.
struct Scene {
  std::vector<Eigen::Vector2d> uv, px;
  Descriptors object, photo;
  std::vector<int> photo_of;  // object feature -> its photo feature (-1: none)
  std::vector<WarpMatch> first;
  TpsWarp warp;
};

Scene MakeScene() {
  std::mt19937 rng(3);
  Scene s;
  const int n = 600;
  s.object = ClusteredDescriptors(n, 200, 14, rng);
  Descriptors decoys = ClusteredDescriptors(n, 200, 14, rng);
  s.photo.resize(2 * n, kDescriptorDim);
  std::uniform_real_distribution<double> u(0, 200), v(0, 150), angle(0, 6.283);
  std::normal_distribution<double> noise(0, 0.3);
  const auto W = [](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(-200 + 2.5 * p.x(), -150 + 2.5 * p.y());
  };
  std::vector<Eigen::Vector2d> fit_uv, fit_px;
  for (int i = 0; i < n; ++i) {
    s.uv.emplace_back(u(rng), v(rng));
    const Eigen::Vector2d at = W(s.uv.back());
    const double b = angle(rng);
    s.px.push_back(at + 1.5 * Eigen::Vector2d(std::cos(b), std::sin(b)) +
                   Eigen::Vector2d(noise(rng), noise(rng)));
    CopyWithNoise(s.object.row(i).data(), 9, rng, s.photo.row(2 * i).data());
    s.photo_of.push_back(2 * i);
    const double a = angle(rng);
    s.px.push_back(at + 0.2 * Eigen::Vector2d(std::cos(a), std::sin(a)));
    s.photo.row(2 * i + 1) = decoys.row(i);
    if (i % 3 == 0) {
      WarpMatch m;
      m.object_feature = i;
      m.query_feature = 2 * i;
      m.uv = s.uv[i];
      m.px_undistorted = s.px[2 * i];
      s.first.push_back(m);
      fit_uv.push_back(m.uv);
      fit_px.push_back(m.px_undistorted);
    }
  }
  s.warp = FitTps(MakeTpsGrid({0, 0}, {200, 150}, 8), fit_uv, fit_px, TpsFitOptions()).warp;
  return s;
}

TEST(GuidedMatching, FindsTheUnmatchedFeaturesNearTheWarpAndNotTheDecoys) {
  const Scene s = MakeScene();
  GuidedMatchOptions o;
  o.enabled = true;
  const std::vector<WarpMatch> guided =
      GuidedMatches(s.warp, s.uv, s.object, s.px, s.photo, s.first, o);
  int right = 0, wrong = 0;
  std::set<int> photo_used;
  for (const WarpMatch& m : s.first) photo_used.insert(m.query_feature);
  for (const WarpMatch& m : guided) {
    EXPECT_NE(m.object_feature % 3, 0) << "a first-pass match found again";
    EXPECT_TRUE(photo_used.insert(m.query_feature).second) << "a photo feature used twice";
    (m.query_feature == s.photo_of[m.object_feature] ? right : wrong)++;
    EXPECT_LT(m.residual_px, 2.5);
  }
  std::printf("guided: %d right, %d wrong of %zu unmatched\n", right, wrong,
              s.uv.size() - s.first.size());
  // Most of the 400 unmatched features are found; a decoy almost never wins.
  EXPECT_GT(right, 300);
  EXPECT_LE(wrong, right / 50);
}

TEST(GuidedMatching, OffFindsNothingAndOptionsAreChecked) {
  const Scene s = MakeScene();
  EXPECT_TRUE(GuidedMatches(s.warp, s.uv, s.object, s.px, s.photo, s.first, {}).empty());
  using testing::ExpectRefused;
  ExpectRefused<GuidedMatchOptions>("radius_px", [](GuidedMatchOptions& o) { o.radius_px = 0; });
  ExpectRefused<GuidedMatchOptions>("ratio", [](GuidedMatchOptions& o) { o.ratio = 1.5; });
  ExpectRefused<GuidedMatchOptions>("distance_quantile",
                                    [](GuidedMatchOptions& o) { o.distance_quantile = -1; });
  ExpectRefused<GuidedMatchOptions>("max_residual_px",
                                    [](GuidedMatchOptions& o) { o.max_residual_px = 0; });
}

}  // namespace
}  // namespace defrecon
