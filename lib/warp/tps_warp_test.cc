#include "warp/tps_warp.h"

#include <gtest/gtest.h>

#include <random>

namespace defrecon {
namespace {

std::vector<Eigen::Vector2d> RandomPoints(int n, const Eigen::Vector2d& lo,
                                          const Eigen::Vector2d& hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y());
  std::vector<Eigen::Vector2d> p(n);
  for (auto& q : p) q = {ux(rng), uy(rng)};
  return p;
}

TEST(TpsWarp, ReproducesAnAffineMapExactly) {
  const TpsGrid grid = MakeTpsGrid({0, 0}, {400, 300}, 8);
  EXPECT_EQ(grid.nx, 8);
  EXPECT_EQ(grid.ny, 6);
  Eigen::Matrix2d a;
  a << 1.7, 0.3, -0.2, 1.4;
  const Eigen::Vector2d t(120, 45);
  const auto p = RandomPoints(150, {0, 0}, {400, 300}, 1);
  std::vector<Eigen::Vector2d> x;
  for (const auto& q : p) x.push_back(a * q + t);
  for (double mu : {-1.0, 0.0, 1e-3, 10.0}) {
    TpsFitOptions options;
    options.mu = mu;
    const TpsFit fit = FitTps(grid, p, x, options);
    // Anywhere, also outside the data (the bending energy of an affine map is zero).
    for (const auto& q : RandomPoints(50, {-50, -50}, {450, 350}, 2)) {
      // Exact up to rounding, for any mu: the affine part is never penalised.
      EXPECT_NEAR((fit.warp(q) - (a * q + t)).norm(), 0.0, 1e-7) << "mu " << mu;
      EXPECT_NEAR((fit.warp.Jacobian(q) - a).norm(), 0.0, 1e-9);
      const auto d = fit.warp.Evaluate(q);
      EXPECT_NEAR(d.hessians[0].norm() + d.hessians[1].norm(), 0.0, 1e-9);
    }
    for (double r : fit.residuals) EXPECT_LT(r, 1e-7);
  }
}

TEST(TpsWarp, DerivativesAgreeWithFiniteDifferences) {
  // A spline with random kernel weights satisfying the side conditions (fitted to a wavy map).
  const TpsGrid grid = MakeTpsGrid({0, 0}, {400, 320}, 6);
  const auto p = RandomPoints(200, {0, 0}, {400, 320}, 3);
  std::vector<Eigen::Vector2d> x;
  for (const auto& q : p)
    x.emplace_back(2 * q.x() + 40 * std::sin(q.y() / 50), 1.5 * q.y() + 30 * std::cos(q.x() / 70));
  TpsFitOptions options;
  options.mu = 1e-6;
  const TpsWarp warp = FitTps(grid, p, x, options).warp;
  ASSERT_GT(warp.kernel_weights().norm(), 1.0);  // a genuinely non-affine spline
  const double h = 1e-3;
  // Include points on centres and between them.
  auto probes = RandomPoints(40, {-20, -20}, {420, 340}, 4);
  probes.push_back(grid.Centres()[7] + Eigen::Vector2d(0.3, -0.2));
  for (const auto& q : probes) {
    const auto d = warp.Evaluate(q);
    EXPECT_NEAR((d.value - warp(q)).norm(), 0.0, 1e-9);
    EXPECT_NEAR((d.jacobian - warp.Jacobian(q)).norm(), 0.0, 1e-9 * (1 + d.jacobian.norm()));
    for (int c = 0; c < 2; ++c) {
      const Eigen::Vector2d e = Eigen::Vector2d::Unit(c) * h;
      const Eigen::Vector2d fd = (warp(q + e) - warp(q - e)) / (2 * h);
      EXPECT_NEAR((d.jacobian.col(c) - fd).norm(), 0.0, 1e-5 * (1 + fd.norm()));
      const Eigen::Matrix2d jp = warp.Evaluate(q + e).jacobian;
      const Eigen::Matrix2d jm = warp.Evaluate(q - e).jacobian;
      for (int r = 0; r < 2; ++r) {
        const Eigen::Vector2d hfd = (jp.row(r) - jm.row(r)).transpose() / (2 * h);
        EXPECT_NEAR((d.hessians[r].col(c) - hfd).norm(), 0.0, 1e-5 * (1 + hfd.norm()))
            << "component " << r << " at " << q.transpose();
      }
    }
    EXPECT_NEAR(d.hessians[0](0, 1), d.hessians[0](1, 0), 1e-9);
  }
}

TEST(TpsWarp, CrossValidationSmoothsNoiseAndFollowsSignal) {
  // A smooth bend observed with 1 px noise: the CV-chosen spline lands closer to the truth
  // than the data are, and much closer than either extreme of the smoothing range.
  const TpsGrid grid = MakeTpsGrid({0, 0}, {400, 300}, 10);
  const auto p = RandomPoints(300, {0, 0}, {400, 300}, 5);
  const auto truth = [](const Eigen::Vector2d& q) {
    return Eigen::Vector2d(300 + 1.8 * q.x() + 60 * std::sin(q.x() / 90),
                           100 + 1.6 * q.y() + 0.0008 * q.x() * q.x());
  };
  std::mt19937 rng(6);
  std::normal_distribution<double> noise(0, 1);
  std::vector<Eigen::Vector2d> x;
  for (const auto& q : p) x.push_back(truth(q) + Eigen::Vector2d(noise(rng), noise(rng)));
  const auto error = [&](const TpsWarp& w) {
    double sum = 0;
    const auto probes = RandomPoints(500, {20, 20}, {380, 280}, 7);
    for (const auto& q : probes) sum += (w(q) - truth(q)).norm();
    return sum / probes.size();
  };
  const TpsFit cv = FitTps(grid, p, x, {});
  EXPECT_EQ(cv.method, SmoothingMethod::kLeaveOneOutCv);
  TpsFitOptions stiff, loose;
  stiff.mu = 10;
  loose.mu = 0;
  const double e_cv = error(cv.warp);
  EXPECT_LT(e_cv, 0.65);  // the data themselves are 1.25 px off on average
  EXPECT_LT(e_cv, error(FitTps(grid, p, x, stiff).warp));
  EXPECT_LT(e_cv, error(FitTps(grid, p, x, loose).warp));
  EXPECT_GT(cv.cv_score, 1.0);  // leave-one-out error includes the 2 px^2 noise
  EXPECT_LT(cv.cv_score, 3.0);
}

TEST(TpsWarp, RejectsTooFewPoints) {
  const TpsGrid grid = MakeTpsGrid({0, 0}, {10, 10}, 4);
  EXPECT_THROW(FitTps(grid, {{1, 1}, {2, 2}}, {{1, 1}, {2, 2}}, {}), std::exception);
}

}  // namespace
}  // namespace defrecon
