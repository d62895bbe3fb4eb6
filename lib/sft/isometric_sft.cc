#include "sft/isometric_sft.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>

#include "util/error.h"
#include "util/statistics.h"

namespace defrecon {

IsometricPoint SolveIsometricPoint(const WarpSample& w, const Eigen::Matrix2d& metric) {
  IsometricPoint out;
  const Eigen::Vector2d& eta = w.eta;
  const Eigen::Matrix2d& J = w.jacobian;
  const double s = 1.0 + eta.squaredNorm();
  const Eigen::Matrix2d N =
      J.transpose() * (Eigen::Matrix2d::Identity() - eta * eta.transpose() / s) * J;
  // Generalised symmetric eigenproblem N v = lambda G v through G = L L^T.
  const Eigen::LLT<Eigen::Matrix2d> llt(metric);
  if (llt.info() != Eigen::Success) return out;
  const Eigen::Matrix2d Linv = llt.matrixL().solve(Eigen::Matrix2d::Identity());
  const Eigen::Matrix2d M = Linv * N * Linv.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(0.5 * (M + M.transpose()),
                                                           Eigen::EigenvaluesOnly);
  const double lambda_max = eig.eigenvalues()(1), lambda_min = eig.eigenvalues()(0);
  if (!(lambda_max > 0) || !std::isfinite(lambda_max)) return out;
  out.valid = true;
  out.depth = 1.0 / std::sqrt(lambda_max);
  out.point = out.depth * Eigen::Vector3d(eta.x(), eta.y(), 1.0);
  out.eigen_gap = (lambda_max - lambda_min) / lambda_max;
  // h h^T = lambda_max G - N is rank one and PSD: h is any column over the root of its
  // diagonal entry (the larger one, for stability).
  const Eigen::Matrix2d A = lambda_max * metric - N;
  const int k = A(0, 0) >= A(1, 1) ? 0 : 1;
  Eigen::Vector2d h = Eigen::Vector2d::Zero();
  if (A(k, k) > 0) h = A.col(k) / std::sqrt(A(k, k));
  const Eigen::Vector2d base = -J.transpose() * eta / s;
  out.log_depth_gradients = {base + h / std::sqrt(s), base - h / std::sqrt(s)};
  return out;
}

std::vector<Eigen::Matrix2d> VertexMetrics(const TriMesh& mesh,
                                           const std::vector<Eigen::Vector3f>& face_metric) {
  std::vector<Eigen::Matrix2d> out(mesh.vertices.size(), Eigen::Matrix2d::Identity());
  if (face_metric.empty()) return out;
  std::vector<Eigen::Matrix2d> sum(mesh.vertices.size(), Eigen::Matrix2d::Zero());
  std::vector<double> weight(mesh.vertices.size(), 0.0);
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    const Eigen::Vector2f e0 = mesh.uv[t[1]] - mesh.uv[t[0]], e1 = mesh.uv[t[2]] - mesh.uv[t[0]];
    const double area = 0.5 * std::abs(e0.x() * e1.y() - e0.y() * e1.x());
    Eigen::Matrix2d G;
    G << face_metric[f][0], face_metric[f][1], face_metric[f][1], face_metric[f][2];
    for (int k = 0; k < 3; ++k) {
      sum[t[k]] += area * G;
      weight[t[k]] += area;
    }
  }
  for (size_t i = 0; i < out.size(); ++i)
    if (weight[i] > 0) out[i] = sum[i] / weight[i];
  return out;
}

namespace {

using Neighbours = std::vector<std::vector<int>>;

// Q = depth (eta; 1) for a vertex's log depth.
Eigen::Vector3d PointAtLogDepth(const WarpSample& sample, double log_depth) {
  return std::exp(log_depth) * Eigen::Vector3d(sample.eta.x(), sample.eta.y(), 1.0);
}

// Stage 1: the pointwise solution at every vertex; `shape` receives which are valid.
void SolvePointwise(const TriMesh& mesh, const std::vector<Eigen::Matrix2d>& metric,
                    const std::function<WarpSample(const Eigen::Vector2d&)>& warp,
                    std::vector<WarpSample>& samples, std::vector<IsometricPoint>& points,
                    std::vector<double>& log_depth, AnalyticShape& shape) {
  for (size_t i = 0; i < samples.size(); ++i) {
    samples[i] = warp(mesh.uv[i].cast<double>());
    points[i] = SolveIsometricPoint(samples[i], metric[i]);
    if (points[i].valid) {
      shape.valid[i] = 1;
      log_depth[i] = std::log(points[i].depth);
      ++shape.num_valid;
    }
  }
}

// Stage 2a: a pointwise depth far from all its neighbours' is wrong (a warp extrapolated past
// its matches, a sliver face's metric): it is dropped and filled like a degenerate vertex, so
// it neither pulls the integration nor flips its neighbours' gradient signs. "Far": 10% in
// depth beyond four times the spread of the neighbours themselves.
void DropOutlyingDepths(const Neighbours& neighbours, const std::vector<double>& log_depth,
                        AnalyticShape& shape) {
  const size_t n = neighbours.size();
  std::vector<char> trusted = shape.valid;
  for (size_t i = 0; i < n; ++i) {
    if (!shape.valid[i]) continue;
    std::vector<double> around;
    for (int j : neighbours[i])
      if (shape.valid[j]) around.push_back(log_depth[j]);
    if (around.size() < 3) continue;
    const double centre = Median(around);
    std::vector<double> spread;
    for (double l : around) spread.push_back(std::abs(l - centre));
    if (std::abs(log_depth[i] - centre) > 0.1 + 4 * Median(spread)) trusted[i] = 0;
  }
  for (size_t i = 0; i < n; ++i)
    if (shape.valid[i] && !trusted[i]) {
      shape.valid[i] = 0;
      --shape.num_valid;
    }
}

// Stage 2b: vertices not `known` take the mean log depth of known neighbours, front by front.
void FillFromNeighbours(const Neighbours& neighbours, std::vector<char> known,
                        std::vector<double>& log_depth) {
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<char> next = known;
    for (size_t i = 0; i < neighbours.size(); ++i) {
      if (known[i]) continue;
      double sum = 0;
      int count = 0;
      for (int j : neighbours[i])
        if (known[j]) sum += log_depth[j], ++count;
      if (count) {
        log_depth[i] = sum / count;
        next[i] = 1;
        changed = true;
      }
    }
    known.swap(next);
  }
}

// Stage 3: the sign of each valid vertex's log-depth gradient, disambiguated: the candidate
// closest to the gradient fitted to the neighbours' log depths. `has_gradient` is 0 where
// there is none (invalid, or neighbours too few to fit one).
void ChooseGradients(const TriMesh& mesh, const Neighbours& neighbours,
                     const std::vector<char>& valid, const std::vector<IsometricPoint>& points,
                     const std::vector<double>& log_depth, std::vector<Eigen::Vector2d>& gradient,
                     std::vector<char>& has_gradient) {
  for (size_t i = 0; i < neighbours.size(); ++i) {
    if (!valid[i]) continue;
    Eigen::Matrix2d AtA = Eigen::Matrix2d::Zero();
    Eigen::Vector2d Atb = Eigen::Vector2d::Zero();
    for (int j : neighbours[i]) {
      const Eigen::Vector2d d = (mesh.uv[j] - mesh.uv[i]).cast<double>();
      AtA += d * d.transpose();
      Atb += d * (log_depth[j] - log_depth[i]);
    }
    if (std::abs(AtA.determinant()) < 1e-12) continue;
    const Eigen::Vector2d fitted = AtA.ldlt().solve(Atb);
    const auto& c = points[i].log_depth_gradients;
    gradient[i] = (c[0] - fitted).squaredNorm() <= (c[1] - fitted).squaredNorm() ? c[0] : c[1];
    has_gradient[i] = 1;
  }
}

// Stage 4: least-squares integration: edges ask l_j - l_i = mean gradient . (p_j - p_i),
// vertices weakly ask for their pointwise value. Exact data satisfy both exactly. A few
// vertices can be far off (a warp extrapolated past the matches, a sliver face of a flattened
// template whose metric is many times the mean), so the solve is iteratively reweighted with
// a Cauchy loss on both kinds of equations. Returns the integrated log depths.
Eigen::VectorXd IntegrateLogDepths(const TriMesh& mesh,
                                   const std::vector<std::pair<int, int>>& edges,
                                   const std::vector<Eigen::Vector2d>& gradient,
                                   const std::vector<char>& has_gradient,
                                   const std::vector<char>& valid,
                                   const std::vector<double>& log_depth, double data_weight_valid) {
  const int n = static_cast<int>(log_depth.size());
  constexpr double kFillWeight = 1e-6;
  constexpr double kDataScale = 0.02, kEdgeScale = 0.01;  // in log depth: 2%, 1%
  constexpr int kReweightings = 5;
  struct EdgeEquation {
    int a, b;
    double target;
  };
  std::vector<EdgeEquation> equations;
  for (const auto& [a, b] : edges) {
    if (!has_gradient[a] && !has_gradient[b]) continue;
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    int count = 0;
    if (has_gradient[a]) g += gradient[a], ++count;
    if (has_gradient[b]) g += gradient[b], ++count;
    g /= count;
    equations.push_back({a, b, g.dot((mesh.uv[b] - mesh.uv[a]).cast<double>())});
  }
  std::vector<double> edge_weight(equations.size(), 1.0), data_weight(n, 1.0);
  Eigen::VectorXd l = Eigen::Map<const Eigen::VectorXd>(log_depth.data(), n);
  const auto cauchy = [](double r, double scale) {
    return 1.0 / (1.0 + (r / scale) * (r / scale));
  };
  for (int round = 0; round <= kReweightings; ++round) {
    std::vector<Eigen::Triplet<double>> triplets;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
    for (size_t e = 0; e < equations.size(); ++e) {
      const auto& [a, b, target] = equations[e];
      const double w = edge_weight[e];
      triplets.emplace_back(a, a, w);
      triplets.emplace_back(b, b, w);
      triplets.emplace_back(a, b, -w);
      triplets.emplace_back(b, a, -w);
      rhs(b) += w * target;
      rhs(a) -= w * target;
    }
    for (int i = 0; i < n; ++i) {
      const double w = (valid[i] ? data_weight_valid : kFillWeight) * data_weight[i];
      triplets.emplace_back(i, i, w);
      rhs(i) += w * log_depth[i];
    }
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(triplets.begin(), triplets.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) break;
    const Eigen::VectorXd solved = solver.solve(rhs);
    if (!solved.allFinite()) break;
    l = solved;
    for (size_t e = 0; e < equations.size(); ++e)
      edge_weight[e] =
          cauchy(l(equations[e].b) - l(equations[e].a) - equations[e].target, kEdgeScale);
    for (int i = 0; i < n; ++i) data_weight[i] = cauchy(l(i) - log_depth[i], kDataScale);
  }
  return l;
}

}  // namespace

AnalyticShape SolveIsometricShape(const TriMesh& mesh, const std::vector<Eigen::Matrix2d>& metric,
                                  const std::function<WarpSample(const Eigen::Vector2d&)>& warp,
                                  bool integrate_gradients, double pointwise_weight) {
  const int n = static_cast<int>(mesh.vertices.size());
  std::vector<IsometricPoint> points(n);
  std::vector<WarpSample> samples(n);
  AnalyticShape shape;
  shape.valid.assign(n, 0);
  std::vector<double> log_depth(n, 0.0);
  SolvePointwise(mesh, metric, warp, samples, points, log_depth, shape);
  shape.vertices.assign(n, Eigen::Vector3d::Zero());
  if (shape.num_valid == 0) return shape;

  const auto edges = MeshEdges(mesh);
  const Neighbours neighbours = VertexNeighbours(static_cast<size_t>(n), edges);
  DropOutlyingDepths(neighbours, log_depth, shape);
  FillFromNeighbours(neighbours, shape.valid, log_depth);
  if (!integrate_gradients) {
    for (int i = 0; i < n; ++i) shape.vertices[i] = PointAtLogDepth(samples[i], log_depth[i]);
    return shape;
  }
  std::vector<Eigen::Vector2d> gradient(n, Eigen::Vector2d::Zero());
  std::vector<char> has_gradient(n, 0);
  ChooseGradients(mesh, neighbours, shape.valid, points, log_depth, gradient, has_gradient);
  const Eigen::VectorXd l = IntegrateLogDepths(mesh, edges, gradient, has_gradient, shape.valid,
                                               log_depth, std::max(pointwise_weight, 1e-6));
  for (int i = 0; i < n; ++i) shape.vertices[i] = PointAtLogDepth(samples[i], l(i));
  return shape;
}

}  // namespace defrecon
