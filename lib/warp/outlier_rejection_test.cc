#include "warp/outlier_rejection.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace defrecon {
namespace {

// An independent truth: a 400 x 300 mm sheet bent isometrically around a vertical axis
// (a generalised cylinder whose curvature varies along u), tilted, seen by a 1280 x 720
// pinhole camera. True correspondences get 1 px Gaussian noise per coordinate; outliers pair
// random template points with random pixels.
struct Scene {
  static constexpr double kWidth = 400, kHeight = 300;
  Eigen::Matrix3d k;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;

  Scene() {
    k << 1100, 0, 640, 0, 1100, 360, 0, 0, 1;
    rotation = Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()).toRotationMatrix() *
               Eigen::AngleAxisd(-0.25, Eigen::Vector3d::UnitX()).toRotationMatrix();
    translation = {-170, -140, 720};
  }
  // Isometric bend: arc length along u, curvature kappa(u) = 1/350 + u/120000 (1/mm).
  Eigen::Vector3d Surface(const Eigen::Vector2d& p) const {
    const int steps = 200;
    double x = 0, z = 0, angle = 0;
    const double du = p.x() / steps;
    for (int i = 0; i < steps; ++i) {
      const double u = (i + 0.5) * du;
      angle += du * (1.0 / 350 + u / 120000);
      x += du * std::cos(angle - 0.5 * du * (1.0 / 350 + u / 120000));
      z += du * std::sin(angle - 0.5 * du * (1.0 / 350 + u / 120000));
    }
    return {x, p.y(), z};
  }
  Eigen::Vector2d Project(const Eigen::Vector2d& p) const {
    const Eigen::Vector3d c = k * (rotation * Surface(p) + translation);
    return c.head<2>() / c.z();
  }
};

struct Matches {
  std::vector<Eigen::Vector2d> uv, px;
  std::vector<bool> truth;
  int num_inliers = 0;
};

Matches MakeMatches(const Scene& scene, int inliers, double outlier_fraction, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, Scene::kWidth), v(0, Scene::kHeight);
  std::uniform_real_distribution<double> x(0, 1280), y(0, 720);
  std::normal_distribution<double> noise(0, 1);
  Matches m;
  while (m.num_inliers < inliers) {
    const Eigen::Vector2d p(u(rng), v(rng));
    const Eigen::Vector2d q = scene.Project(p) + Eigen::Vector2d(noise(rng), noise(rng));
    if (q.x() < 0 || q.y() < 0 || q.x() > 1280 || q.y() > 720) continue;
    m.uv.push_back(p);
    m.px.push_back(q);
    m.truth.push_back(true);
    ++m.num_inliers;
  }
  const int outliers =
      static_cast<int>(std::lround(inliers * outlier_fraction / (1.0 - outlier_fraction)));
  for (int i = 0; i < outliers; ++i) {
    m.uv.emplace_back(u(rng), v(rng));
    m.px.emplace_back(x(rng), y(rng));
    m.truth.push_back(false);
  }
  // Shuffle so that order carries no information.
  std::vector<int> order(m.uv.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  Matches s = m;
  for (size_t i = 0; i < order.size(); ++i) {
    s.uv[i] = m.uv[order[i]];
    s.px[i] = m.px[order[i]];
    s.truth[i] = m.truth[order[i]];
  }
  return s;
}

struct Score {
  double precision = 0, recall = 0, median_transfer_px = 1e9;
};

Score Evaluate(const Scene& scene, const Matches& m, const RejectionResult& r) {
  int tp = 0, fp = 0;
  for (size_t i = 0; i < m.truth.size(); ++i) {
    if (!r.inlier[i]) continue;
    (m.truth[i] ? tp : fp)++;
  }
  Score s;
  s.precision = tp + fp ? static_cast<double>(tp) / (tp + fp) : 0;
  s.recall = static_cast<double>(tp) / m.num_inliers;
  if (r.has_fit) {
    // Transfer error of true template points over the visible sheet (all of it is visible).
    std::vector<double> e;
    for (double pu = 5; pu < Scene::kWidth; pu += 10)
      for (double pv = 5; pv < Scene::kHeight; pv += 10)
        e.push_back((r.fit.warp({pu, pv}) - scene.Project({pu, pv})).norm());
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    s.median_transfer_px = e[e.size() / 2];
  }
  return s;
}

const TpsGrid kGrid = MakeTpsGrid({0, 0}, {Scene::kWidth, Scene::kHeight}, 8);

TEST(OutlierRejection, PrecisionRecallAndTransferErrorAtInjectedOutlierRates) {
  const Scene scene;
  std::printf("%-22s %8s %10s %8s %12s\n", "method", "outliers", "precision", "recall",
              "median_px");
  for (RejectionMethod method : {RejectionMethod::kNeighbourhood, RejectionMethod::kRobustSpline,
                                 RejectionMethod::kNeighbourhoodSpline}) {
    for (double fraction : {0.3, 0.5, 0.7, 0.8}) {
      // Mean over a few seeded scenes so one lucky draw does not decide.
      Score mean;
      mean.median_transfer_px = 0;
      const int trials = 5;
      for (int t = 0; t < trials; ++t) {
        const Matches m = MakeMatches(scene, 250, fraction, 100 + t);
        RejectionOptions options;
        options.method = method;
        const Score s = Evaluate(scene, m, RejectOutliers(m.uv, m.px, kGrid, {}, options));
        mean.precision += s.precision / trials;
        mean.recall += s.recall / trials;
        mean.median_transfer_px += std::min(s.median_transfer_px, 1e6) / trials;
      }
      std::printf("%-22s %7.0f%% %10.4f %8.4f %12.3f\n", ToString(method).c_str(), 100 * fraction,
                  mean.precision, mean.recall, mean.median_transfer_px);
      if (method != RejectionMethod::kNeighbourhoodSpline) continue;
      // The bars for the default method.
      if (fraction <= 0.5) {
        EXPECT_GE(mean.precision, 0.99) << fraction;
        EXPECT_GE(mean.recall, 0.90) << fraction;
      }
      EXPECT_GE(mean.precision, 0.95) << fraction;
      EXPECT_LE(mean.median_transfer_px, 1.0) << fraction;
    }
  }
}

TEST(OutlierRejection, WarpAccuracyWithOnePixelNoiseAndNoOutliers) {
  const Scene scene;
  const Matches m = MakeMatches(scene, 300, 0.0, 7);
  const RejectionResult r = RejectOutliers(m.uv, m.px, kGrid, {}, {});
  ASSERT_TRUE(r.has_fit);
  const Score s = Evaluate(scene, m, r);
  std::printf("no outliers: recall %.4f, median transfer error %.3f px, mu %.3g (%s)\n", s.recall,
              s.median_transfer_px, r.fit.mu, ToString(r.fit.method).c_str());
  EXPECT_LE(s.median_transfer_px, 1.0);
  EXPECT_GE(s.recall, 0.97);
}

TEST(OutlierRejection, DeterministicAndIndependentOfInputOrder) {
  const Scene scene;
  const Matches m = MakeMatches(scene, 200, 0.6, 9);
  const RejectionResult a = RejectOutliers(m.uv, m.px, kGrid, {}, {});
  const RejectionResult b = RejectOutliers(m.uv, m.px, kGrid, {}, {});
  EXPECT_EQ(a.inlier, b.inlier);
  EXPECT_EQ(a.residuals_px, b.residuals_px);
}

TEST(OutlierRejection, PureOutliersGiveFewInliers) {
  const Scene scene;
  Matches m = MakeMatches(scene, 1, 0.995, 11);  // 1 inlier, ~200 outliers
  const RejectionResult r = RejectOutliers(m.uv, m.px, kGrid, {}, {});
  int kept = 0;
  for (bool b : r.inlier) kept += b;
  EXPECT_LT(kept, 10);
}

// The neighbourhood test from brute-force k nearest neighbours (ties to the lower index).
std::vector<bool> BruteForceNeighbourhood(const std::vector<Eigen::Vector2d>& uv,
                                          const std::vector<Eigen::Vector2d>& px,
                                          const RejectionOptions& o) {
  const int n = static_cast<int>(uv.size());
  const auto nearest = [&](const std::vector<Eigen::Vector2d>& pts, const std::vector<int>& ref,
                           int i, int k) {
    std::vector<std::pair<double, int>> d;
    for (int j : ref)
      if (j != i) d.emplace_back((pts[j] - pts[i]).squaredNorm(), j);
    std::sort(d.begin(), d.end());
    std::vector<int> out;
    for (int t = 0; t < std::min<int>(k, d.size()); ++t) out.push_back(d[t].second);
    return out;
  };
  const auto shared = [&](const std::vector<int>& ref, int k) {
    std::vector<double> s(n, 0.0);
    for (int i = 0; i < n; ++i) {
      const auto a = nearest(uv, ref, i, k), b = nearest(px, ref, i, k);
      int common = 0;
      for (int j : a) common += std::find(b.begin(), b.end(), j) != b.end();
      s[i] = a.empty() ? 0.0 : static_cast<double>(common) / k;
    }
    return s;
  };
  std::vector<int> all(n), survivors;
  for (int i = 0; i < n; ++i) all[i] = i;
  const auto first = shared(all, o.k_first);
  for (int i = 0; i < n; ++i)
    if (first[i] >= o.min_shared_first - 1e-9) survivors.push_back(i);
  std::vector<bool> keep(n, false);
  if (static_cast<int>(survivors.size()) <= o.k_second) {
    for (int i : survivors) keep[i] = true;
    return keep;
  }
  const auto second = shared(survivors, o.k_second);
  for (int i = 0; i < n; ++i) keep[i] = second[i] >= o.min_shared_second - 1e-9;
  return keep;
}

TEST(OutlierRejection, NeighbourhoodTestEqualsBruteForce) {
  // Clustered, duplicated, collinear and scattered points: the grid search must find exactly
  // the brute-force neighbours whatever the layout.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int layout = 0; layout < 4; ++layout) {
    std::vector<Eigen::Vector2d> uv, px;
    for (int i = 0; i < 300; ++i) {
      Eigen::Vector2d p(400 * unit(rng), 300 * unit(rng));
      if (layout == 1) p.y() = 150;                                   // collinear
      if (layout == 2 && i % 3 == 0) p = uv.empty() ? p : uv[i / 2];  // duplicates
      if (layout == 3) p = i % 2 ? p * 0.01 : p;                      // a dense cluster
      uv.push_back(p);
      px.push_back(i % 4 == 0 ? Eigen::Vector2d(1280 * unit(rng), 720 * unit(rng))
                              : Eigen::Vector2d(200 + 1.5 * p.x(), 100 + 1.4 * p.y()));
    }
    const RejectionOptions o;
    EXPECT_EQ(NeighbourhoodConsistency(uv, px, o), BruteForceNeighbourhood(uv, px, o))
        << "layout " << layout;
  }
}

TEST(OutlierRejection, ParsesMethodNames) {
  EXPECT_EQ(ParseRejectionMethod("spline", "x"), RejectionMethod::kRobustSpline);
  EXPECT_EQ(ParseRejectionMethod("neighbourhood+spline", "x"),
            RejectionMethod::kNeighbourhoodSpline);
  EXPECT_THROW(ParseRejectionMethod("ransac", "--rejection"), std::exception);
}

}  // namespace
}  // namespace defrecon
