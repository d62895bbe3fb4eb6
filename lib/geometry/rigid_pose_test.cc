#include "geometry/rigid_pose.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

namespace defrecon {
namespace {

TEST(FitRigidPose, RecoversAMotionAndIgnoresZeroWeightPairs) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.3, -1.0, 0.4).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(10, -20, 500);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-100, 100);
  std::vector<Eigen::Vector3d> source, target;
  std::vector<double> weights;
  for (int i = 0; i < 50; ++i) {
    source.emplace_back(u(rng), u(rng), 0.2 * u(rng));
    target.push_back(R * source.back() + t);
    weights.push_back(1.0 + i % 3);
  }
  const RigidPose plain = FitRigidPose(source, target);
  EXPECT_LT((plain.R - R).norm(), 1e-9);
  EXPECT_LT((plain.t - t).norm(), 1e-7);
  // Corrupt pairs with zero weight change nothing; a mirror image still gives a rotation.
  target[3] += Eigen::Vector3d(300, 0, 0);
  weights[3] = 0;
  const RigidPose weighted = FitRigidPose(source, target, weights);
  EXPECT_LT((weighted.R - R).norm(), 1e-9);
  std::vector<Eigen::Vector3d> mirrored;
  for (const auto& p : source) mirrored.emplace_back(-p.x(), p.y(), p.z());
  EXPECT_NEAR(FitRigidPose(source, mirrored).R.determinant(), 1.0, 1e-9);
}

TEST(FitRigidPose, RefusesUnpairedSetsAndNoWeight) {
  const std::vector<Eigen::Vector3d> a(3, Eigen::Vector3d::Ones()), b(2, Eigen::Vector3d::Ones());
  EXPECT_THROW(FitRigidPose(a, b), std::exception);
  EXPECT_THROW(FitRigidPose(a, a, {1, 1}), std::exception);
  EXPECT_THROW(FitRigidPose(a, a, {0, 0, 0}), std::exception);
}

}  // namespace
}  // namespace defrecon
