#include "meshing/rigid_alignment.h"

#include <Eigen/Dense>
#include <limits>

#include "geometry/rigid_pose.h"

namespace defrecon {
namespace {

// Rows: principal axes, longest first, right-handed.
Eigen::Matrix3d PrincipalAxes(const std::vector<Eigen::Vector3d>& p, Eigen::Vector3d* centre) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& x : p) c += x;
  c /= static_cast<double>(p.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& x : p) cov += (x - c) * (x - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Matrix3d r;
  r.row(0) = eig.eigenvectors().col(2).transpose();
  r.row(1) = eig.eigenvectors().col(1).transpose();
  r.row(2) = r.row(0).cross(r.row(1));
  *centre = c;
  return r;
}

// Nearest samples by brute force: the sets compared here have thousands of points.
RigidAlignment Icp(const std::vector<Eigen::Vector3d>& source,
                   const std::vector<Eigen::Vector3d>& target, RigidAlignment a, int iterations) {
  std::vector<Eigen::Vector3d> matched(source.size());
  for (int it = 0; it <= iterations; ++it) {
    double sq = 0;
    for (size_t i = 0; i < source.size(); ++i) {
      const Eigen::Vector3d p = a.Apply(source[i]);
      double best = std::numeric_limits<double>::max();
      for (const auto& q : target) {
        const double d = (q - p).squaredNorm();
        if (d < best) {
          best = d;
          matched[i] = q;
        }
      }
      sq += best;
    }
    a.rmse = std::sqrt(sq / static_cast<double>(source.size()));
    if (it == iterations) break;
    const RigidPose p = FitRigidPose(source, matched);
    a.R = p.R;
    a.t = p.t;
  }
  return a;
}

}  // namespace

RigidAlignment AlignRigidIcp(const std::vector<Eigen::Vector3d>& source,
                             const std::vector<Eigen::Vector3d>& target, int iterations) {
  RigidAlignment best;
  best.rmse = std::numeric_limits<double>::max();
  if (source.empty() || target.empty()) return best;
  Eigen::Vector3d cs, ct;
  const Eigen::Matrix3d rs = PrincipalAxes(source, &cs), rt = PrincipalAxes(target, &ct);
  for (int flip = 0; flip < 4; ++flip) {
    const Eigen::Vector3d signs(flip & 1 ? -1 : 1, flip & 2 ? -1 : 1,
                                (flip == 1 || flip == 2) ? -1 : 1);
    RigidAlignment start;
    start.R = rt.transpose() * signs.asDiagonal() * rs;
    start.t = ct - start.R * cs;
    const RigidAlignment a = Icp(source, target, start, iterations);
    if (a.rmse < best.rmse) best = a;
  }
  return best;
}

}  // namespace defrecon
