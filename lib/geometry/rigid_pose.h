#pragma once

#include <Eigen/Core>
#include <vector>

namespace defrecon {

// A rigid motion: target point = R * source + t (an object's pose: camera-frame point =
// R * local + t, millimetres; camera frame x right, y down, z forward).
struct RigidPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& local) const { return R * local + t; }
};

// The proper rotation and translation that best map `source` onto the paired `target` in the
// weighted least-squares sense (Kabsch). `weights` empty: all 1. Needs paired sets of the same
// size with a positive total weight.
RigidPose FitRigidPose(const std::vector<Eigen::Vector3d>& source,
                       const std::vector<Eigen::Vector3d>& target,
                       const std::vector<double>& weights = {});

}  // namespace defrecon
