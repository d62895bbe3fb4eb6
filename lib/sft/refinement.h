#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <vector>

#include "geometry/mesh.h"

namespace ceres {
class CostFunction;
class Problem;
}  // namespace ceres

namespace defrecon {

// An inlier match seen through the mesh: the template feature's face and barycentric
// coordinates, and where the photo sees it (undistorted pixels).
struct MeshObservation {
  int face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

// Adds a deformation model's energy over the vertex blocks `x` (one per vertex, camera
// frame). A family of n terms weighted by sqrt(num_observations / n) weighs as much as the
// reprojection whatever the mesh density.
using DeformationEnergy = std::function<void(std::vector<Eigen::Vector3d>& x,
                                             double num_observations, ceres::Problem& problem)>;

struct RefineOptions {
  double huber_px = 2.0;  // robust loss scale of the reprojection residuals
  // The weight of the model's constraint: isometric, on (|Xi - Xj| - Lij) / Lij, so that
  // 0.1% strain weighs about 1 px (bench_reconstruct prints 100 and 10000 beside it);
  // conformal, on the angle distortion of each face. Extensible objects have their own
  // stiffness instead.
  double isometry_weight = 1000.0;
  // On the Laplacian over the mean edge length. Off by default: it makes each solver
  // iteration several times dearer, past the per-object time budget, for a smaller gain
  // (README, measured accuracy, gives both).
  double bending_weight = 0.0;
  // The solve ends at whichever comes first. Past them the solver crawls along the weakly
  // observed depth, small cost changes for many iterations, fitting the noise: stopping at
  // 1e-4 instead of 1e-3 (before 82279ff) left every hard set's median and mean error higher
  // (9307: 0.120 against 0.110% median), make eval's sheets and cushions the same or worse as
  // reconstructed, and bench_reconstruct's sheet at 0.461 against 0.403 mm, its refinement in
  // 39 against 26 ms (at 82279ff).
  int max_iterations = 30;
  double function_tolerance = 1e-3;
  // Photos without calibration (default camera): refine the focal length with the shape.
  // Isometry and perspective determine it; a weak log prior holds it in near-affine views.
  // Solved in depth-scaled coordinates: each vertex block holds (X, Y, Z / s) of the camera-
  // frame point at focal scale s, so that s alone moves the shape along the rays, its image
  // kept, and the focal length's valley with the depth lies along one axis.
  bool refine_focal = false;
  double focal_prior_weight = 1.0;
  // Further terms beside the model's (the photometric one), on the same vertex blocks.
  DeformationEnergy extra_energy;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct RefineReport {
  int iterations = 0;
  bool converged = false;
  double initial_cost = 0, final_cost = 0;
  double reprojection_rms_px = 0;  // over the observations, after refinement
  double initial_reprojection_rms_px = 0;
  double isometry_rms = 0;               // RMS relative edge-length error, after
  double focal_scale = 1.0;              // refined fx, fy over the given ones
  std::vector<double> model_parameters;  // the deformation model's own unknowns, refined
  double time_ms = 0;
};

// The point (face, barycentric) of a shape with the mesh's faces (`v`: one position per
// vertex), and an observation's.
Eigen::Vector3d PointOn(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& v, int face,
                        const Eigen::Vector3d& barycentric);
Eigen::Vector3d PointOn(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& v,
                        const MeshObservation& o);

// RMS distance between two shapes, vertex by vertex (0 when their sizes differ or are 0).
double RmsDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b);

// Reprojection error RMS (pixels) of the observations for a shape (camera frame, K).
// Each error capped at `cap_px` (the rolled start compares starting shapes so, that a few bad
// matches do not decide).
double ReprojectionRms(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& vertices,
                       const std::vector<MeshObservation>& observations, const Eigen::Matrix3d& K,
                       double cap_px = std::numeric_limits<double>::infinity());

// RMS of (|Xi - Xj| - Lij) / Lij over the mesh edges, Lij from the template `mesh.vertices`.
double IsometryRms(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& vertices);

// The refinement's residuals, with their Jacobians by hand (tested against automatic
// differentiation): the reprojection of an observation's point sum_k b_k X_k over the vertex
// blocks X0, X1, X2 and the focal scale (ProjectionResidual), and weight (|Xa - Xb| - L) / L
// over Xa, Xb.
ceres::CostFunction* NewReprojectionCost(const Eigen::Vector3d& barycentric,
                                         const Eigen::Vector2d& pixel, const Eigen::Matrix3d& K);
ceres::CostFunction* NewEdgeLengthCost(double length, double weight);

// A term over vertex blocks (camera frame), the focal scale and other blocks, in the depth-
// scaled coordinates of RefineVertices with the focal length free: its blocks are the same,
// a vertex's holding (X, Y, Z / s), with the focal scale s appended last when `inner` does not
// take it. Takes ownership of `inner`.
enum class TermBlock { kOther, kVertex, kFocal };
ceres::CostFunction* NewDepthScaledCost(const ceres::CostFunction* inner,
                                        std::vector<TermBlock> blocks);

// (|Xa - Xb| - Lab) / Lab on every edge, times `weight`, Lab from the template T.
void AddEdgeStrainEnergy(const TriMesh& mesh, std::vector<Eigen::Vector3d>& x, double weight,
                         double num_observations, ceres::Problem& problem);

// Refines the vertex positions (camera frame, mm) with Ceres from `initial`: robust
// reprojection of the observations through their barycentric positions, the model's
// `energy`, and a bending term on the Laplacian relative to the template's own (DefSLAM /
// SfT toolbox style) when options.bending_weight > 0.
std::vector<Eigen::Vector3d> RefineVertices(const TriMesh& mesh,
                                            const std::vector<Eigen::Vector3d>& initial,
                                            const std::vector<MeshObservation>& observations,
                                            const Eigen::Matrix3d& K, const RefineOptions& options,
                                            const DeformationEnergy& energy, RefineReport* report);

// RefineVertices with the isometric energy: edge strain weighted by options.isometry_weight.
std::vector<Eigen::Vector3d> RefineShape(const TriMesh& mesh,
                                         const std::vector<Eigen::Vector3d>& initial,
                                         const std::vector<MeshObservation>& observations,
                                         const Eigen::Matrix3d& K, const RefineOptions& options,
                                         RefineReport* report);

}  // namespace defrecon
