#include "sft/continuation.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "geometry/rigid_pose.h"
#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {

namespace {

// The k supported vertices nearest to `uv` in the template, with Gaussian weights whose width
// is the k-th one's distance.
struct Neighbourhood {
  std::vector<int> vertices;
  std::vector<double> weights;
};

Neighbourhood Nearest(const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& anchors,
                      const Eigen::Vector2d& p, size_t k,
                      std::vector<std::pair<double, int>>& scratch) {
  scratch.resize(anchors.size());
  for (size_t a = 0; a < anchors.size(); ++a)
    scratch[a] = {(uv[anchors[a]] - p).squaredNorm(), anchors[a]};
  std::partial_sort(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(k),
                    scratch.end());
  const double sigma2 = std::max(scratch[k - 1].first, 1e-12);
  Neighbourhood out;
  for (size_t j = 0; j < k; ++j) {
    out.vertices.push_back(scratch[j].second);
    out.weights.push_back(std::exp(-0.5 * scratch[j].first / sigma2));
  }
  return out;
}

// The weighted mean of the points `at` (one per vertex) over a neighbourhood (its weights are
// positive: the k-th nearest gets exp(-1/2)).
Eigen::Vector2d WeightedMean(const Neighbourhood& n, const std::vector<Eigen::Vector2d>& at) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double total = 0;
  for (size_t j = 0; j < n.vertices.size(); ++j) {
    sum += n.weights[j] * at[n.vertices[j]];
    total += n.weights[j];
  }
  return sum / total;
}

// The rigid motion taking the reference onto the shape over a neighbourhood.
RigidPose FitNeighbourhood(const std::vector<Eigen::Vector3d>& reference,
                           const std::vector<Eigen::Vector3d>& shape, const Neighbourhood& n) {
  std::vector<Eigen::Vector3d> from, to;
  for (int v : n.vertices) {
    from.push_back(reference[v]);
    to.push_back(shape[v]);
  }
  return FitRigidPose(from, to, n.weights);
}

Eigen::Vector3d Log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// The rotation field around a patch of supported vertices, relative to the patch's mean
// rotation R0: w(uv) = c + B (uv - centroid), each rotation placed at the centroid of the
// patch it was fitted on.
struct RotationTrend {
  Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity();
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  Eigen::Matrix3d coefficients = Eigen::Matrix3d::Zero();  // rows c, B's u and v columns

  // The rotation the trend reaches at p, at most max_turn from R0.
  Eigen::Matrix3d At(const Eigen::Vector2d& p, double max_turn) const {
    const Eigen::Vector2d d = p - centroid;
    Eigen::Vector3d w =
        (coefficients.row(0) + d.x() * coefficients.row(1) + d.y() * coefficients.row(2))
            .transpose();
    if (!w.allFinite()) return R0;
    if (w.norm() > max_turn) w *= max_turn / w.norm();
    return Exp(w) * R0;
  }
};

RotationTrend FitTrend(const Neighbourhood& n, const Eigen::Matrix3d& R0,
                       const std::vector<Eigen::Matrix3d>& rotation,
                       const std::vector<Eigen::Vector2d>& rotation_at) {
  RotationTrend trend;
  trend.R0 = R0;
  trend.centroid = WeightedMean(n, rotation_at);
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d rhs = Eigen::Matrix3d::Zero();
  for (size_t j = 0; j < n.vertices.size(); ++j) {
    const int v = n.vertices[j];
    const Eigen::Vector2d d = rotation_at[v] - trend.centroid;
    const Eigen::Vector3d row(1, d.x(), d.y());
    M += n.weights[j] * row * row.transpose();
    rhs += n.weights[j] * row * Log(rotation[v] * R0.transpose()).transpose();
  }
  // A faint ridge on the trend: a direction the patch does not span gets none.
  const double ridge = 1e-6 * (M(1, 1) + M(2, 2));
  M(1, 1) += ridge;
  M(2, 2) += ridge;
  trend.coefficients = M.fullPivLu().solve(rhs);
  return trend;
}

}  // namespace

void ContinuationOptions::Check() const {
  const char* where = "ContinuationOptions";
  CheckAtLeast(where, "neighbours", neighbours, 3);
  CheckAtLeast(where, "rotation_neighbours", rotation_neighbours, 3);
  CheckAtLeast(where, "trend_neighbours", trend_neighbours, 3);
  CheckAtLeast(where, "max_turn", max_turn, 0);
}

Continuation ParseContinuation(const std::string& name) {
  if (name == "bending") return Continuation::kBending;
  if (name == "template") return Continuation::kTemplate;
  Fail("", "--continuation", "expected bending or template, got \"" + name + "\"");
}

std::vector<Eigen::Vector3d> ContinueUnsupported(const TriMesh& mesh,
                                                 const std::vector<Eigen::Vector3d>& shape,
                                                 const std::vector<char>& supported,
                                                 const ContinuationOptions& options,
                                                 const std::vector<Eigen::Vector3d>* reference_in) {
  options.Check();
  const size_t n = mesh.vertices.size();
  if (shape.size() != n || supported.size() != n)
    Fail("ContinueUnsupported", "shape", "expected one position and one flag per vertex");
  if (reference_in && reference_in->size() != n)
    Fail("ContinueUnsupported", "reference", "expected one position per vertex");
  const std::vector<Eigen::Vector3d> template_shape =
      reference_in ? std::vector<Eigen::Vector3d>() : VertexPositions(mesh);
  const std::vector<Eigen::Vector3d>& reference = reference_in ? *reference_in : template_shape;
  std::vector<int> anchors;
  for (size_t i = 0; i < n; ++i)
    if (supported[i]) anchors.push_back(static_cast<int>(i));
  std::vector<Eigen::Vector3d> out = shape;
  if (anchors.size() < 3 || anchors.size() == n) return out;
  std::vector<Eigen::Vector2d> uv(n);
  for (size_t i = 0; i < n; ++i) uv[i] = mesh.uv[i].cast<double>();
  const size_t k = std::min(anchors.size(), static_cast<size_t>(options.neighbours));
  std::vector<std::pair<double, int>> scratch;

  // The reference moved rigidly onto each unsupported vertex's neighbours: the kTemplate
  // result, and the kBending one's reference rotation and fallback.
  std::vector<int> unknown(n, -1);
  std::vector<int> unsupported;
  std::vector<Eigen::Matrix3d> rotation(n, Eigen::Matrix3d::Identity());
  std::vector<Neighbourhood> near(n);
  for (size_t i = 0; i < n; ++i) {
    if (supported[i]) continue;
    unknown[i] = static_cast<int>(unsupported.size());
    unsupported.push_back(static_cast<int>(i));
    near[i] = Nearest(uv, anchors, uv[i], k, scratch);
    const RigidPose pose = FitNeighbourhood(reference, shape, near[i]);
    out[i] = pose.Apply(reference[i]);
    rotation[i] = pose.R;
  }
  if (options.mode == Continuation::kTemplate) return out;

  // Each supported vertex's rotation, from the patch of supported vertices around it, placed
  // at the patch's (weighted) centroid: at the border the patch lies to one side.
  const size_t kr = std::min(anchors.size(), static_cast<size_t>(options.rotation_neighbours));
  std::vector<Eigen::Vector2d> rotation_at(n, Eigen::Vector2d::Zero());
  for (int a : anchors) {
    const Neighbourhood patch = Nearest(uv, anchors, uv[a], kr, scratch);
    rotation[a] = FitNeighbourhood(reference, shape, patch).R;
    rotation_at[a] = WeightedMean(patch, uv);
  }
  // The trend is fitted on the patch around the nearest supported vertex (once per such
  // vertex: many unsupported ones share it): the supported vertices nearest to a far
  // unsupported one lie along the border, which has no extent across it.
  const size_t kt = std::min(anchors.size(), static_cast<size_t>(options.trend_neighbours));
  std::vector<std::optional<RotationTrend>> trends(n);
  for (int i : unsupported) {
    std::optional<RotationTrend>& trend = trends[near[i].vertices[0]];
    if (!trend) {
      const Neighbourhood patch = Nearest(uv, anchors, uv[near[i].vertices[0]], kt, scratch);
      trend = FitTrend(patch, FitNeighbourhood(reference, shape, patch).R, rotation, rotation_at);
    }
    rotation[i] = trend->At(uv[i], options.max_turn);
  }

  // Positions: every edge touching an unsupported vertex is the template's edge turned by its
  // ends' mean rotation, X_a - X_b = R_ab (T_a - T_b), in least squares with the supported
  // positions fixed; a faint pull towards the rigid continuation keeps a part that touches no
  // supported vertex (a separate piece of the mesh) in place.
  const int m = static_cast<int>(unsupported.size());
  constexpr double kPull = 1e-4;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 3);
  for (int j = 0; j < m; ++j) {
    triplets.emplace_back(j, j, kPull);
    rhs.row(j) = kPull * out[unsupported[j]].transpose();
  }
  for (const auto& [a, b] : MeshEdges(mesh)) {
    const int ua = unknown[a], ub = unknown[b];
    if (ua < 0 && ub < 0) continue;
    const Eigen::Vector3d e = 0.5 * (rotation[a] + rotation[b]) * (reference[a] - reference[b]);
    // (X_a - X_b - e)^2: d/dX_a = X_a - X_b - e, d/dX_b = -(X_a - X_b - e).
    if (ua >= 0) {
      triplets.emplace_back(ua, ua, 1.0);
      rhs.row(ua) += e.transpose();
      if (ub >= 0)
        triplets.emplace_back(ua, ub, -1.0);
      else
        rhs.row(ua) += shape[b].transpose();
    }
    if (ub >= 0) {
      triplets.emplace_back(ub, ub, 1.0);
      rhs.row(ub) -= e.transpose();
      if (ua >= 0)
        triplets.emplace_back(ub, ua, -1.0);
      else
        rhs.row(ub) += shape[a].transpose();
    }
  }
  Eigen::SparseMatrix<double> A(m, m);
  A.setFromTriplets(triplets.begin(), triplets.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success) return out;
  const Eigen::MatrixXd x = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !x.allFinite()) return out;
  for (int j = 0; j < m; ++j) out[unsupported[j]] = x.row(j).transpose();
  return out;
}

}  // namespace defrecon
