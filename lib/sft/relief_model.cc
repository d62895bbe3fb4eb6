// Relief: every point of the surface moves only along the normal of the template's base
// plane, its x-y plane as sfm-template frames it (the principal plane of the object, z
// towards the cameras it was photographed from). The footprint on that plane is kept, the
// heights above it are free but smooth: a cushion squashed or puffed on its seams, an
// inflatable on its base, a relief pressed in or out. Such a surface stretches (a cushion
// puffed 13% higher has 1% more area), which an isometric model cannot follow except by
// shrinking the whole object towards the camera: the stretch becomes a depth error of the
// same order, most of a cushion's error in a photo (hard sets with cushions at 57967ea:
// scaled to the best depth, their median error was half). The footprint is what fixes the
// depth here, as the boundary conditions do in the elastic shape-from-template of Malti,
// Bartoli and Hartley, "A linear least-squares solution to elastic shape-from-template",
// CVPR 2015. The energy: each vertex's position on the base plane against the template's
// (weighed as the isometric model's edges: a deviation of one mean edge length costs as much
// as a relative strain of 1), the Laplacian of the heights against the template's, the
// bending of the height change (kHeightSmoothness), and a weak pull of each height towards
// the template's (kHeightPull). The base plane's pose is an unknown of
// the refinement, started where it best fits the start. The analytical start is the
// isometric one (DeformationModel's): the height change is small against the template's
// relief.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>

#include "geometry/rigid_pose.h"
#include "sft/deformation_model.h"

namespace defrecon {
namespace {

// Pixels a height Laplacian one mean edge length off the template's costs, against the
// footprint's isometry_weight. On the cushions of hard sets 9401 / 9402 / 9403 (development
// seeds, fresh ingests at 6acd148), 30 against 3: median error 0.32 / 0.24 / 0.23% against
// 0.40 / 0.27 / 0.26%, mean 0.40 / 0.33 / 0.34% against 0.43 / 0.37 / 0.40%.
constexpr double kHeightSmoothness = 30;
// The same for a height one mean edge length off the template's: a weak pull towards the
// rest shape, the guess where nothing is matched (as the other non-developable models'
// continuation is). On the same cushions, 1 against 0 and 10: mean error 0.40 / 0.33 /
// 0.34% against 0.47 / 0.38 / 0.40% and 0.62 / 0.46 / 0.63%.
constexpr double kHeightPull = 1;

// The base frame's pose: angle-axis (3) then translation (3), base -> camera.
constexpr int kPoseSize = 6;

template <typename T>
void ToBase(const T* pose, const T* x, T* local) {
  const T d[3] = {x[0] - pose[3], x[1] - pose[4], x[2] - pose[5]};
  const T inverse[3] = {-pose[0], -pose[1], -pose[2]};
  ceres::AngleAxisRotatePoint(inverse, d, local);
}

// The vertex in the base frame against the template's: its footprint (x, y) weighed by
// `footprint`, its height z by `pull`.
struct BaseFrameCost {
  BaseFrameCost(const Eigen::Vector3d& rest, double footprint, double pull)
      : rest_(rest), footprint_(footprint), pull_(pull) {}
  template <typename T>
  bool operator()(const T* pose, const T* x, T* r) const {
    T local[3];
    ToBase(pose, x, local);
    r[0] = T(footprint_) * (local[0] - T(rest_.x()));
    r[1] = T(footprint_) * (local[1] - T(rest_.y()));
    r[2] = T(pull_) * (local[2] - T(rest_.z()));
    return true;
  }
  Eigen::Vector3d rest_;
  double footprint_, pull_;
};

// w (height Laplacian - the template's): blocks pose, the vertex, then its neighbours. The
// translation drops out of a Laplacian, so only the base normal is needed.
struct HeightLaplacianCost {
  HeightLaplacianCost(int neighbours, double rest, double weight)
      : n_(neighbours), rest_(rest), w_(weight) {}
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    T lap[3] = {p[1][0], p[1][1], p[1][2]};
    for (int k = 0; k < n_; ++k)
      for (int c = 0; c < 3; ++c) lap[c] -= p[k + 2][c] / T(n_);
    const T inverse[3] = {-p[0][0], -p[0][1], -p[0][2]};
    T local[3];
    ceres::AngleAxisRotatePoint(inverse, lap, local);
    r[0] = T(w_) * (local[2] - T(rest_));
    return true;
  }
  int n_;
  double rest_, w_;
};

class ReliefModel : public DeformationModel {
 public:
  DeformationKind kind() const override { return DeformationKind::kRelief; }
  void AddEnergy(const SftInput& input, const RefineOptions& options,
                 std::vector<Eigen::Vector3d>& x, std::vector<double>& parameters,
                 double num_observations, ceres::Problem& problem) const override {
    const TriMesh& m = input.templ;
    const size_t n = m.vertices.size();
    const std::vector<Eigen::Vector3d> rest = VertexPositions(m);
    const RigidPose base = FitRigidPose(rest, x);
    parameters.assign(kPoseSize, 0.0);
    const Eigen::Matrix<double, 3, 3, Eigen::ColMajor> R = base.R;
    ceres::RotationMatrixToAngleAxis(R.data(), parameters.data());
    for (int c = 0; c < 3; ++c) parameters[3 + c] = base.t[c];
    double* pose = parameters.data();

    const auto edges = MeshEdges(m);
    const double mean_edge = MeanEdgeLength(m, edges);
    if (!(mean_edge > 0)) return;
    // Per-vertex families, normalised by their count as RefineVertices' are.
    const double scale = std::sqrt(num_observations / std::max<size_t>(n, 1)) / mean_edge;
    for (size_t i = 0; i < n; ++i)
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<BaseFrameCost, 3, kPoseSize, 3>(
              new BaseFrameCost(rest[i], options.isometry_weight * scale, kHeightPull * scale)),
          nullptr, pose, x[i].data());
    const std::vector<std::vector<int>> neighbours = VertexNeighbours(n, edges);
    for (size_t i = 0; i < n; ++i) {
      const std::vector<int>& around = neighbours[i];
      if (around.size() < 2) continue;
      double rest_laplacian = rest[i].z();
      for (int j : around) rest_laplacian -= rest[j].z() / around.size();
      auto* cost =
          new ceres::DynamicAutoDiffCostFunction<HeightLaplacianCost, 4>(new HeightLaplacianCost(
              static_cast<int>(around.size()), rest_laplacian, kHeightSmoothness * scale));
      std::vector<double*> blocks = {pose, x[i].data()};
      cost->AddParameterBlock(kPoseSize);
      cost->AddParameterBlock(3);
      for (int j : around) {
        blocks.push_back(x[j].data());
        cost->AddParameterBlock(3);
      }
      cost->SetNumResiduals(1);
      problem.AddResidualBlock(cost, nullptr, blocks);
    }
  }
};

}  // namespace

std::unique_ptr<DeformationModel> MakeReliefModel() { return std::make_unique<ReliefModel>(); }

}  // namespace defrecon
