#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "geometry/mesh.h"

namespace defrecon {

// The warp seen in normalised image coordinates at a template point p:
// eta = K^-1 W(p) (undistorted) and its Jacobian J = d eta / d p (2 x 2).
struct WarpSample {
  Eigen::Vector2d eta = Eigen::Vector2d::Zero();
  Eigen::Matrix2d jacobian = Eigen::Matrix2d::Zero();
};

// Pointwise analytical isometric shape-from-template (Bartoli et al. CVPR 2012 / TPAMI 2015).
// With s = 1 + eta^T eta and N = J^T (I - eta eta^T / s) J, isometry phi^T phi = G gives
//   G / gamma^2 - N = h h^T  (rank one, h = sqrt(s) (grad gamma / gamma + J^T eta / s)),
// so 1 / gamma^2 is the largest generalised eigenvalue of (N, G) and Q = gamma (eta; 1).
struct IsometricPoint {
  bool valid = false;  // false when the warp is degenerate here (lambda_max <= 0)
  double depth = 0;    // gamma: Q = gamma (eta; 1), so Q.z() = gamma
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  // The two candidates for grad(gamma) / gamma (the sign of h is unknown) and the gap
  // between the eigenvalues, which says how well determined the depth is.
  std::array<Eigen::Vector2d, 2> log_depth_gradients;
  double eigen_gap = 0;
};

// `metric` is the template's metric G at p (identity for a developable template in mm).
IsometricPoint SolveIsometricPoint(const WarpSample& warp, const Eigen::Matrix2d& metric);

// Per-vertex metric of a template mesh: G = J^T J of the affine map P -> T on each face,
// area-weighted over the faces around a vertex. Identity when `face_metric` is empty.
std::vector<Eigen::Matrix2d> VertexMetrics(const TriMesh& mesh,
                                           const std::vector<Eigen::Vector3f>& face_metric);

// (The per-face metric itself is geometry/mesh.h FaceMetrics.)

struct AnalyticShape {
  std::vector<Eigen::Vector3d> vertices;  // camera frame
  std::vector<char> valid;                // vertex had a well-posed analytical depth
  int num_valid = 0;
};

// The analytical solution at every mesh vertex (uv = P). Vertices where the solution is
// degenerate get the depth of their valid neighbours (by repeated averaging), so the result
// is a complete initial shape. Depths are then smoothed by integrating the disambiguated
// depth gradients (the two-fold sign of h chosen by agreement with neighbours) in a
// least-squares sense, which is what makes the pointwise solution usable as a start.
// `integrate_gradients` false keeps the pointwise depths (exact for an exact warp; the
// integration adds a discretisation error of the order of the edge length squared).
// `pointwise_weight` is the weight of the pointwise depths against the gradients: about 0
// integrates the gradients alone, which is the conformal solution up to a global scale (the
// gradients are the same for both models: Bartoli et al. TPAMI 2015, section 5).
AnalyticShape SolveIsometricShape(const TriMesh& mesh, const std::vector<Eigen::Matrix2d>& metric,
                                  const std::function<WarpSample(const Eigen::Vector2d&)>& warp,
                                  bool integrate_gradients = true, double pointwise_weight = 0.05);

}  // namespace defrecon
