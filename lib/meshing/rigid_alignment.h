#pragma once

#include <Eigen/Core>
#include <vector>

namespace defrecon {

// A rigid motion: target = R * source + t.
struct RigidAlignment {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double rmse = 0;  // to the nearest target samples
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return R * p + t; }
};

// Rigid (scale kept) alignment of `source` onto a dense sampling of a surface by ICP, started
// from the four proper rotations matching the principal axes of both sets; the best run wins.
// For measuring a template against a true surface, whose frames differ.
RigidAlignment AlignRigidIcp(const std::vector<Eigen::Vector3d>& source,
                             const std::vector<Eigen::Vector3d>& target_samples,
                             int iterations = 40);

}  // namespace defrecon
