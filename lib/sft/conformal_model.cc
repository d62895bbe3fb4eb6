// Conformal: angles are kept and the local scale is free (materials that inflate or shrink
// locally). The analytical start follows Bartoli, Gérard, Chadebecq, Collins and Pizarro,
// "Shape-from-Template", TPAMI 2015, section 5: the conformal solution's log-depth gradient is
// the isometric one's, but its depth is only known up to a global factor, so the gradients are
// integrated alone; that factor is fixed by the template's area, which the refinement keeps
// too. The energy is each face's conformal distortion, the anisotropy of the metric tensor of
// its affine map from the template, zero exactly for a similarity.
#include <ceres/ceres.h>

#include <cmath>

#include "sft/deformation_model.h"

namespace defrecon {
namespace {

Eigen::Vector3d Corner(const std::vector<Eigen::Vector3d>& x, const TriMesh& m, size_t f, int k) {
  return x[static_cast<size_t>(m.faces[f][k])];
}

double Area(const TriMesh& m, const std::vector<Eigen::Vector3d>& x) {
  double a = 0;
  for (size_t f = 0; f < m.faces.size(); ++f)
    a += 0.5 * (Corner(x, m, f, 1) - Corner(x, m, f, 0))
                   .cross(Corner(x, m, f, 2) - Corner(x, m, f, 0))
                   .norm();
  return a;
}

// The shape scaled about the camera centre to the template's area (the reprojection is
// unchanged).
void ScaleToTemplateArea(const TriMesh& m, std::vector<Eigen::Vector3d>& x) {
  const double area = Area(m, x), rest = Area(m, VertexPositions(m));
  if (!(area > 0) || !(rest > 0)) return;
  const double s = std::sqrt(rest / area);
  for (Eigen::Vector3d& v : x) v *= s;
}

// (C11 - C22, 2 C12) / (C11 + C22) of C = F^T F, F the face's affine map from its rest
// triangle (in the triangle's own orthonormal frame, `rest_inverse` = D^-1 of its edges).
struct ConformalCost {
  ConformalCost(const Eigen::Matrix2d& rest_inverse, double weight)
      : m_(rest_inverse), w_(weight) {}
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, T* r) const {
    T f0[3], f1[3];
    for (int c = 0; c < 3; ++c) {
      const T d1 = x1[c] - x0[c], d2 = x2[c] - x0[c];
      f0[c] = d1 * m_(0, 0) + d2 * m_(1, 0);
      f1[c] = d1 * m_(0, 1) + d2 * m_(1, 1);
    }
    const T c11 = f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2];
    const T c22 = f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2];
    const T c12 = f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2];
    const T trace = c11 + c22 + T(1e-12);
    r[0] = T(w_) * (c11 - c22) / trace;
    r[1] = T(w_) * T(2) * c12 / trace;
    return true;
  }
  Eigen::Matrix2d m_;
  double w_;
};

// A weak pull of each face's area towards the template's: it holds the global scale, which
// neither the reprojection nor the angles see, without resisting local scale changes (those
// the angles and the reprojection decide).
struct AreaCost {
  AreaCost(double rest_area, double weight) : rest_(rest_area), w_(weight) {}
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, T* r) const {
    T a[3], b[3];
    for (int c = 0; c < 3; ++c) a[c] = x1[c] - x0[c], b[c] = x2[c] - x0[c];
    const T n0 = a[1] * b[2] - a[2] * b[1], n1 = a[2] * b[0] - a[0] * b[2],
            n2 = a[0] * b[1] - a[1] * b[0];
    const T area = T(0.5) * ceres::sqrt(n0 * n0 + n1 * n1 + n2 * n2 + T(1e-18));
    r[0] = T(w_) * (area / T(rest_) - T(1));
    return true;
  }
  double rest_, w_;
};

class ConformalModel : public DeformationModel {
 public:
  DeformationKind kind() const override { return DeformationKind::kConformal; }
  AnalyticShape Start(const SftInput& input, std::string*) const override {
    AnalyticShape shape = SolveIsometricShape(input.templ, input.metric, input.warp, true, 0);
    ScaleToTemplateArea(input.templ, shape.vertices);
    return shape;
  }
  void AddEnergy(const SftInput& input, const RefineOptions& options,
                 std::vector<Eigen::Vector3d>& x, std::vector<double>&, double num_observations,
                 ceres::Problem& problem) const override {
    constexpr double kAreaWeight = 0.1;
    const TriMesh& m = input.templ;
    const std::vector<Eigen::Vector3d> t = VertexPositions(m);
    const double scale = std::sqrt(num_observations / std::max<size_t>(m.faces.size(), 1));
    for (size_t f = 0; f < m.faces.size(); ++f) {
      const Eigen::Vector3d a = Corner(t, m, f, 1) - Corner(t, m, f, 0);
      const Eigen::Vector3d b = Corner(t, m, f, 2) - Corner(t, m, f, 0);
      const Eigen::Vector3d e1 = a.normalized(), e2 = a.cross(b).cross(a).normalized();
      Eigen::Matrix2d rest;
      rest << a.norm(), b.dot(e1), 0, b.dot(e2);
      const double area = 0.5 * a.cross(b).norm();
      if (!(area > 0) || std::abs(rest.determinant()) < 1e-12) continue;
      double* v[3];
      for (int k = 0; k < 3; ++k) v[k] = x[static_cast<size_t>(m.faces[f][k])].data();
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<ConformalCost, 2, 3, 3, 3>(
              new ConformalCost(rest.inverse(), options.isometry_weight * scale)),
          nullptr, v[0], v[1], v[2]);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AreaCost, 1, 3, 3, 3>(
                                   new AreaCost(area, kAreaWeight * scale)),
                               nullptr, v[0], v[1], v[2]);
    }
  }
  std::vector<Eigen::Vector3d> Refine(const SftInput& input,
                                      const std::vector<Eigen::Vector3d>& start,
                                      const RefineOptions& options,
                                      RefineReport* report) const override {
    std::vector<Eigen::Vector3d> x = DeformationModel::Refine(input, start, options, report);
    ScaleToTemplateArea(input.templ, x);
    if (report) report->isometry_rms = IsometryRms(input.templ, x);
    return x;
  }
};

}  // namespace

std::unique_ptr<DeformationModel> MakeConformalModel() {
  return std::make_unique<ConformalModel>();
}

}  // namespace defrecon
