#include "meshing/flattening.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace defrecon {
namespace {

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Vector3d Lift(const Eigen::Vector2f& p) { return {p.x(), p.y(), 0.0}; }

}  // namespace

FlatteningDistortion MeasureFlattening(const TriMesh& mesh) {
  FlatteningDistortion d;
  const double area_t = SurfaceArea(mesh), area_p = UvArea(mesh);
  d.area_ratio = area_t > 0 ? area_p / area_t : 0;
  double angle_sum = 0, log_area_sum = 0;
  size_t corners = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d t[3] = {mesh.vertices[f[0]].cast<double>(),
                                  mesh.vertices[f[1]].cast<double>(),
                                  mesh.vertices[f[2]].cast<double>()};
    const Eigen::Vector3d p[3] = {Lift(mesh.uv[f[0]]), Lift(mesh.uv[f[1]]), Lift(mesh.uv[f[2]])};
    for (int k = 0; k < 3; ++k) {
      const int a = (k + 1) % 3, b = (k + 2) % 3;
      const double diff =
          std::abs(Angle(t[a] - t[k], t[b] - t[k]) - Angle(p[a] - p[k], p[b] - p[k])) * 180.0 /
          M_PI;
      angle_sum += diff;
      d.max_angle_deg = std::max(d.max_angle_deg, diff);
      ++corners;
    }
    const double ft = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).norm();
    const double fp = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (ft > 0 && fp > 0) log_area_sum += ft * std::abs(std::log(fp / ft));
  }
  d.mean_angle_deg = corners ? angle_sum / static_cast<double>(corners) : 0;
  d.mean_area = area_t > 0 ? log_area_sum / area_t : 0;
  return d;
}

}  // namespace defrecon
