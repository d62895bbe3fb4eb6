#include "geometry/rigid_pose.h"

#include <Eigen/LU>
#include <Eigen/SVD>

#include "util/error.h"

namespace defrecon {

RigidPose FitRigidPose(const std::vector<Eigen::Vector3d>& source,
                       const std::vector<Eigen::Vector3d>& target,
                       const std::vector<double>& weights) {
  if (source.size() != target.size() || (!weights.empty() && weights.size() != source.size()))
    Fail("FitRigidPose", "points", "expected paired sets (and one weight per pair)");
  const auto weight = [&](size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  double total = 0;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < source.size(); ++i) {
    total += weight(i);
    cs += weight(i) * source[i];
    ct += weight(i) * target[i];
  }
  if (!(total > 0)) Fail("FitRigidPose", "weights", "expected a positive total weight");
  cs /= total;
  ct /= total;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < source.size(); ++i)
    h += weight(i) * (source[i] - cs) * (target[i] - ct).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  RigidPose pose;
  pose.R = svd.matrixV() * d * svd.matrixU().transpose();
  pose.t = ct - pose.R * cs;
  return pose;
}

}  // namespace defrecon
