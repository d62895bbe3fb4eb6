// Extensible: the surface may stretch, at a cost set by the material's stiffness (rubber,
// knitted cloth, puffed cushions). The surface is isometric to the template stretched by one
// affine map S of its parameterization (a homogeneous strain, 3 unknowns: S symmetric), and
// S - I costs the elastic energy of that strain, the membrane term of Malti, Hartley, Bartoli
// and Kim, "Monocular template-based 3D reconstruction of extensible surfaces with local
// linear elasticity", CVPR 2013, for a strain constant over the surface. Stiffness is in units
// of the reprojection: a uniform stretch e of the whole surface costs as much as every match
// being stiffness * e pixels off (schemas/object.schema.json). Deviations from the stretched
// template's edge lengths cost as in the isometric model. The homogeneous strain is what
// makes an anisotropic stretch observable on a bent surface, as the focal length is in
// Bartoli and Collins' self-calibration: a free local strain would let the depth slide along
// the rays at no cost. The start is the isometric one: the stretch is small against the bend.
#include <ceres/ceres.h>

#include <cmath>

#include "sft/deformation_model.h"

namespace defrecon {
namespace {

// (|Xa - Xb| - L) / L with L the template edge stretched by S: L = ratio |S d|, d the edge in
// the parameterization and ratio its template length over |d| (1 for a developable sheet).
struct StretchedEdgeCost {
  StretchedEdgeCost(const Eigen::Vector2d& d, double ratio, double weight)
      : d_(d), ratio_(ratio), w_(weight) {}
  template <typename T>
  bool operator()(const T* a, const T* b, const T* s, T* r) const {
    const T u = s[0] * T(d_.x()) + s[1] * T(d_.y()), v = s[1] * T(d_.x()) + s[2] * T(d_.y());
    const T rest = T(ratio_) * ceres::sqrt(u * u + v * v + T(1e-18));
    const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    const T now = ceres::sqrt(dx * dx + dy * dy + dz * dz + T(1e-12));
    r[0] = T(w_) * (now - rest) / rest;
    return true;
  }
  Eigen::Vector2d d_;
  double ratio_, w_;
};

// The elastic energy of the homogeneous strain: |S - I| (Frobenius) times the weight.
struct StrainCost {
  explicit StrainCost(double weight) : w_(weight) {}
  template <typename T>
  bool operator()(const T* s, T* r) const {
    r[0] = T(w_) * (s[0] - T(1));
    r[1] = T(w_) * T(std::sqrt(2.0)) * s[1];
    r[2] = T(w_) * (s[2] - T(1));
    return true;
  }
  double w_;
};

class ExtensibleModel : public DeformationModel {
 public:
  explicit ExtensibleModel(double stiffness) : stiffness_(stiffness) {}
  DeformationKind kind() const override { return DeformationKind::kExtensible; }
  void AddEnergy(const SftInput& input, const RefineOptions& options,
                 std::vector<Eigen::Vector3d>& x, std::vector<double>& parameters,
                 double num_observations, ceres::Problem& problem) const override {
    parameters = {1.0, 0.0, 1.0};  // S = I: the template's own lengths
    double* s = parameters.data();
    const TriMesh& m = input.templ;
    const auto edges = MeshEdges(m);
    const double scale = std::sqrt(num_observations / std::max<size_t>(edges.size(), 1));
    for (const auto& [a, b] : edges) {
      const Eigen::Vector2d d = (m.uv[b] - m.uv[a]).cast<double>();
      const double rest = (m.vertices[a] - m.vertices[b]).cast<double>().norm();
      if (!(d.norm() > 0) || !(rest > 0)) continue;
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<StretchedEdgeCost, 1, 3, 3, 3>(
              new StretchedEdgeCost(d, rest / d.norm(), options.isometry_weight * scale)),
          nullptr, x[a].data(), x[b].data(), s);
    }
    // A uniform stretch e: |S - I| = sqrt(2) e, so the weight sqrt(n / 2) k makes it cost
    // n (k e)^2, every match k e pixels off.
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<StrainCost, 3, 3>(
                                 new StrainCost(stiffness_ * std::sqrt(num_observations / 2))),
                             nullptr, s);
  }

 private:
  double stiffness_;
};

}  // namespace

std::unique_ptr<DeformationModel> MakeExtensibleModel(double stiffness) {
  return std::make_unique<ExtensibleModel>(stiffness);
}

}  // namespace defrecon
