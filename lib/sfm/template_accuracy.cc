#include "sfm/template_accuracy.h"

#include <algorithm>
#include <cmath>

namespace defrecon {

TemplateAccuracy MeasureTemplateAccuracy(const TriMesh& mesh, const SurfaceModel& truth) {
  std::vector<Eigen::Vector3d> samples;
  const Eigen::Vector2d size = truth.size_mm();
  for (double u = 0; u <= size.x(); u += 2)
    for (double v = 0; v <= size.y(); v += 2) samples.push_back(truth.Point({u, v}));
  std::vector<Eigen::Vector3d> vertices;
  for (const auto& p : mesh.vertices) vertices.push_back(p.cast<double>());
  TemplateAccuracy a;
  a.alignment = AlignRigidIcp(vertices, samples);
  double sq = 0;
  for (const auto& p : vertices) {
    const Eigen::Vector3d local = a.alignment.Apply(p);
    const double d = (truth.Point(truth.ClosestUv(local)) - local).norm();
    sq += d * d;
    a.max_mm = std::max(a.max_mm, d);
  }
  a.rmse_mm = vertices.empty() ? 0 : std::sqrt(sq / static_cast<double>(vertices.size()));
  return a;
}

}  // namespace defrecon
