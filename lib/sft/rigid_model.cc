// Rigid: the template moves as a whole (boxes, boards). The start is the template posed by
// PnP (AP3P of Ke and Roumeliotis, "An efficient algebraic solution to the perspective-three-
// point problem", CVPR 2017, in RANSAC, then Levenberg-Marquardt on the consensus); the
// refinement is over the pose's six degrees of freedom only, with the same robust
// reprojection as the deformable models (the gold-standard pose of Hartley and Zisserman,
// "Multiple View Geometry", 2nd ed., chapter 7).
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <chrono>

#include "geometry/rigid_pose.h"
#include "sft/deformation_model.h"
#include "sft/projection_residual.h"

namespace defrecon {
namespace {

// The observation's template point moved by the pose (angle-axis, translation), reprojected
// (ProjectionResidual).
struct PoseReprojectionCost {
  PoseReprojectionCost(const Eigen::Vector3d& point, const Eigen::Vector2d& pixel,
                       const Eigen::Matrix3d& K)
      : p_(point), pixel_(pixel), K_(K) {}
  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* scale, T* r) const {
    const T local[3] = {T(p_.x()), T(p_.y()), T(p_.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(rotation, local, q);
    for (int c = 0; c < 3; ++c) q[c] += translation[c];
    ProjectionResidual(K_, pixel_, scale, q, r);
    return true;
  }
  Eigen::Vector3d p_;
  Eigen::Vector2d pixel_;
  Eigen::Matrix3d K_;
};

class RigidModel : public DeformationModel {
 public:
  DeformationKind kind() const override { return DeformationKind::kRigid; }
  AnalyticShape Start(const SftInput& input, std::string* reason) const override {
    AnalyticShape shape;
    shape.vertices = PoseTemplate(input, false);  // Refine does the least squares
    if (shape.vertices.empty()) {
      if (reason)
        *reason = "rigid pose: fewer than 6 matches agree on a pose in front of the camera";
      return shape;
    }
    shape.valid.assign(shape.vertices.size(), 1);
    shape.num_valid = static_cast<int>(shape.vertices.size());
    return shape;
  }
  void AddEnergy(const SftInput&, const RefineOptions&, std::vector<Eigen::Vector3d>&,
                 std::vector<double>&, double, ceres::Problem&) const override {
  }  // Refine keeps the template's shape
  std::vector<Eigen::Vector3d> Refine(const SftInput& input,
                                      const std::vector<Eigen::Vector3d>& start,
                                      const RefineOptions& options,
                                      RefineReport* report) const override;
};

std::vector<Eigen::Vector3d> RigidModel::Refine(const SftInput& input,
                                                const std::vector<Eigen::Vector3d>& start,
                                                const RefineOptions& options,
                                                RefineReport* report) const {
  options.Check();
  const auto begin = std::chrono::steady_clock::now();
  const TriMesh& m = input.templ;
  const std::vector<Eigen::Vector3d> rest = VertexPositions(m);
  // The start need not be rigid (another model's shape): its closest pose.
  const RigidPose pose = FitRigidPose(rest, start);
  double rotation[3], translation[3] = {pose.t.x(), pose.t.y(), pose.t.z()}, scale = 1.0;
  const Eigen::Matrix<double, 3, 3, Eigen::ColMajor> R = pose.R;
  ceres::RotationMatrixToAngleAxis(R.data(), rotation);

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (const MeshObservation& o : input.observations)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PoseReprojectionCost, 2, 3, 3, 1>(
                                 new PoseReprojectionCost(PointOn(m, rest, o), o.pixel, input.K)),
                             new ceres::HuberLoss(options.huber_px), rotation, translation, &scale);
  if (input.observations.empty()) problem.AddParameterBlock(&scale, 1);
  if (options.refine_focal && !input.observations.empty()) {
    problem.SetParameterLowerBound(&scale, 0, 0.25);
    problem.SetParameterUpperBound(&scale, 0, 4.0);
  } else {
    problem.SetParameterBlockConstant(&scale);
  }
  ceres::Solver::Options solver;
  // 7 unknowns: the normal equations are tiny, and the pose converges in a few steps.
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = 50;
  solver.num_threads = 1;
  solver.function_tolerance = 1e-7;
  ceres::Solver::Summary summary;
  if (!input.observations.empty()) ceres::Solve(solver, &problem, &summary);

  Eigen::Matrix<double, 3, 3, Eigen::ColMajor> refined;
  ceres::AngleAxisToRotationMatrix(rotation, refined.data());
  std::vector<Eigen::Vector3d> x;
  for (const Eigen::Vector3d& v : rest)
    x.push_back(refined * v + Eigen::Vector3d(translation[0], translation[1], translation[2]));
  if (report) {
    RefineReport& r = *report;
    r = RefineReport();
    r.iterations = static_cast<int>(summary.iterations.size());
    r.converged = summary.termination_type == ceres::CONVERGENCE;
    r.initial_cost = summary.initial_cost;
    r.final_cost = summary.final_cost;
    r.focal_scale = scale;
    r.initial_reprojection_rms_px = ReprojectionRms(m, start, input.observations, input.K);
    Eigen::Matrix3d K = input.K;
    K.topRows<2>().leftCols<2>() *= scale;
    r.reprojection_rms_px = ReprojectionRms(m, x, input.observations, K);
    r.isometry_rms = IsometryRms(m, x);
    r.time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  }
  return x;
}

}  // namespace

std::unique_ptr<DeformationModel> MakeRigidModel() { return std::make_unique<RigidModel>(); }

}  // namespace defrecon
