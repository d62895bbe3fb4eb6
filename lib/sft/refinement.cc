#include "sft/refinement.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "util/option_check.h"

namespace defrecon {
namespace {

struct FocalPriorCost {
  explicit FocalPriorCost(double weight) : weight_(weight) {}
  template <typename T>
  bool operator()(const T* scale, T* r) const {
    r[0] = T(weight_) * log(scale[0]);
    return true;
  }
  double weight_;
};

// Laplacian of the shape against the template's: flat rest shapes (developable templates)
// use the vector form; curved ones compare magnitudes, which is rotation invariant.
class LaplacianCost : public ceres::CostFunction {
 public:
  LaplacianCost(int num_neighbours, double rest_norm, double scale)
      : n_(num_neighbours), rest_norm_(rest_norm), scale_(scale) {
    set_num_residuals(rest_norm_ > 0 ? 1 : 3);
    for (int k = 0; k <= n_; ++k) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    Eigen::Vector3d lap = Eigen::Map<const Eigen::Vector3d>(x[0]);
    for (int k = 1; k <= n_; ++k) lap -= Eigen::Map<const Eigen::Vector3d>(x[k]) / n_;
    if (rest_norm_ <= 0) {
      for (int c = 0; c < 3; ++c) r[c] = scale_ * lap[c];
      if (jac) {
        for (int k = 0; k <= n_; ++k) {
          if (!jac[k]) continue;
          const double w = k == 0 ? scale_ : -scale_ / n_;
          Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jac[k]);
          J = w * Eigen::Matrix3d::Identity();
        }
      }
      return true;
    }
    const double norm = std::sqrt(lap.squaredNorm() + 1e-12);
    r[0] = scale_ * (norm - rest_norm_);
    if (jac) {
      const Eigen::Vector3d g = lap / norm;
      for (int k = 0; k <= n_; ++k) {
        if (!jac[k]) continue;
        const double w = k == 0 ? scale_ : -scale_ / n_;
        Eigen::Map<Eigen::RowVector3d> J(jac[k]);
        J = w * g.transpose();
      }
    }
    return true;
  }

 private:
  int n_;
  double rest_norm_, scale_;
};

// Reprojection of sum_k b_k X_k (ProjectionResidual's), differentiated by hand: these two
// families are nearly all of every refinement's Jacobian, whose evaluation was about a sixth
// of its time with automatic differentiation (bench_reconstruct's Ceres report at 8c286ac);
// by hand a refinement on the hard sets took 22.6 against 23.6 ms (at c2e56d6).
class ReprojectionCost : public ceres::SizedCostFunction<2, 3, 3, 3, 1> {
 public:
  ReprojectionCost(const Eigen::Vector3d& b, const Eigen::Vector2d& pixel, const Eigen::Matrix3d& K)
      : b_(b), pixel_(pixel), K_(K) {}
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) p += b_[k] * Eigen::Map<const Eigen::Vector3d>(x[k]);
    const bool clamped = p.z() <= 1e-9;  // ProjectionResidual's: in front, flat in depth
    if (clamped) p.z() = 1e-9;
    const double s = x[3][0], iz = 1 / p.z(), u = p.x() * iz, v = p.y() * iz;
    const double fu = K_(0, 0) * u + K_(0, 1) * v, fv = K_(1, 1) * v;
    r[0] = s * fu + K_(0, 2) - pixel_.x();
    r[1] = s * fv + K_(1, 2) - pixel_.y();
    if (!jac) return true;
    // d r / d p, row-major 2 x 3.
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> dp;
    dp << K_(0, 0), K_(0, 1), clamped ? 0.0 : -fu, 0, K_(1, 1), clamped ? 0.0 : -fv;
    dp *= s * iz;
    for (int k = 0; k < 3; ++k) {
      if (!jac[k]) continue;
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jac[k]);
      J = b_[k] * dp;
    }
    if (jac[3]) jac[3][0] = fu, jac[3][1] = fv;
    return true;
  }

 private:
  Eigen::Vector3d b_;
  Eigen::Vector2d pixel_;
  Eigen::Matrix3d K_;
};

// weight (|a - b| - L) / L.
class EdgeLengthCost : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  EdgeLengthCost(double length, double weight) : length_(length), weight_(weight) {}
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    const Eigen::Vector3d d =
        Eigen::Map<const Eigen::Vector3d>(x[0]) - Eigen::Map<const Eigen::Vector3d>(x[1]);
    const double norm = std::sqrt(d.squaredNorm() + 1e-12);
    r[0] = weight_ * (norm - length_) / length_;
    if (!jac) return true;
    const Eigen::Vector3d g = weight_ / (length_ * norm) * d;
    for (int k = 0; k < 2; ++k) {
      if (!jac[k]) continue;
      Eigen::Map<Eigen::Vector3d> J(jac[k]);
      J = k == 0 ? g : Eigen::Vector3d(-g);
    }
    return true;
  }

 private:
  double length_, weight_;
};

// A term of the refinement with the focal length free, in depth-scaled coordinates: each
// vertex block holds (X, Y, Z / s) of the camera-frame point (X, Y, Z) at focal scale s, so
// that s moves every point along the ray of its pixel (its image fixed) and the cost changes
// with s only through the shape. In camera coordinates the focal length and the depth form a
// curved valley (a longer focal length needs every point further away) that Levenberg-
// Marquardt follows in small steps; in these it is along one axis. `inner` is the term in
// camera coordinates; its blocks are kept, with s appended when it does not take it.
class DepthScaledCost : public ceres::CostFunction {
 public:
  using Block = TermBlock;
  DepthScaledCost(const ceres::CostFunction* inner, std::vector<Block> blocks)
      : inner_(inner), blocks_(std::move(blocks)) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
    focal_ = static_cast<int>(std::find(blocks_.begin(), blocks_.end(), Block::kFocal) -
                              blocks_.begin());
    if (focal_ == static_cast<int>(blocks_.size())) mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(double const* const* y, double* r, double** jac) const override {
    const size_t n = blocks_.size();
    const double s = y[focal_][0];
    std::vector<Eigen::Vector3d> points(n);
    std::vector<const double*> x(n);
    for (size_t k = 0; k < n; ++k) {
      x[k] = y[k];
      if (blocks_[k] != Block::kVertex) continue;
      points[k] = Eigen::Vector3d(y[k][0], y[k][1], s * y[k][2]);
      x[k] = points[k].data();
    }
    if (!jac) return inner_->Evaluate(x.data(), r, nullptr);
    // The inner Jacobians of the vertices and s, which s's gathers; the others' as asked.
    const int m = num_residuals();
    std::vector<std::vector<double>> own(n);
    std::vector<double*> inner_jac(n);
    for (size_t k = 0; k < n; ++k) {
      inner_jac[k] = jac[k];
      if (blocks_[k] == Block::kOther) continue;
      own[k].assign(static_cast<size_t>(m * parameter_block_sizes()[k]), 0.0);
      inner_jac[k] = own[k].data();
    }
    if (!inner_->Evaluate(x.data(), r, inner_jac.data())) return false;
    double* ds = jac[focal_];
    if (ds) std::fill(ds, ds + m, 0.0);
    for (size_t k = 0; k < n; ++k) {
      if (blocks_[k] == Block::kFocal && ds)
        for (int i = 0; i < m; ++i) ds[i] += own[k][i];
      if (blocks_[k] != Block::kVertex) continue;
      for (int i = 0; i < m; ++i) {
        if (ds) ds[i] += own[k][3 * i + 2] * y[k][2];
        own[k][3 * i + 2] *= s;
      }
      if (jac[k]) std::copy(own[k].begin(), own[k].end(), jac[k]);
    }
    return true;
  }

 private:
  std::unique_ptr<const ceres::CostFunction> inner_;
  std::vector<Block> blocks_;
  int focal_ = 0;  // the index of s's block
};

// `terms`' residual blocks (which it does not own) added to `problem`, which has the
// `vertices` and `focal` blocks, in depth-scaled coordinates over the same blocks
// (DepthScaledCost).
void AddDepthScaled(const ceres::Problem& terms, const std::vector<Eigen::Vector3d>& vertices,
                    double* focal, ceres::Problem& problem) {
  const double* first = vertices.empty() ? nullptr : vertices.front().data();
  const double* last = vertices.empty() ? nullptr : vertices.back().data();
  std::vector<ceres::ResidualBlockId> ids;
  terms.GetResidualBlocks(&ids);
  for (const ceres::ResidualBlockId id : ids) {
    std::vector<double*> blocks;
    terms.GetParameterBlocksForResidualBlock(id, &blocks);
    std::vector<TermBlock> kinds;
    for (double* b : blocks)
      kinds.push_back(b == focal ? TermBlock::kFocal
                      : std::less_equal<const double*>()(first, b) &&
                              std::less_equal<const double*>()(b, last)
                          ? TermBlock::kVertex
                          : TermBlock::kOther);
    if (std::find(kinds.begin(), kinds.end(), TermBlock::kFocal) == kinds.end())
      blocks.push_back(focal);
    // Ceres hands the loss back const; `problem` owns it from here.
    problem.AddResidualBlock(
        new DepthScaledCost(terms.GetCostFunctionForResidualBlock(id), std::move(kinds)),
        const_cast<ceres::LossFunction*>(terms.GetLossFunctionForResidualBlock(id)), blocks);
  }
}

}  // namespace

ceres::CostFunction* NewReprojectionCost(const Eigen::Vector3d& barycentric,
                                         const Eigen::Vector2d& pixel, const Eigen::Matrix3d& K) {
  return new ReprojectionCost(barycentric, pixel, K);
}

ceres::CostFunction* NewEdgeLengthCost(double length, double weight) {
  return new EdgeLengthCost(length, weight);
}

ceres::CostFunction* NewDepthScaledCost(const ceres::CostFunction* inner,
                                        std::vector<TermBlock> blocks) {
  return new DepthScaledCost(inner, std::move(blocks));
}

Eigen::Vector3d PointOn(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& v, int face,
                        const Eigen::Vector3d& barycentric) {
  const auto& f = mesh.faces[face];
  return barycentric[0] * v[f[0]] + barycentric[1] * v[f[1]] + barycentric[2] * v[f[2]];
}

Eigen::Vector3d PointOn(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& v,
                        const MeshObservation& o) {
  return PointOn(mesh, v, o.face, o.barycentric);
}

double RmsDistance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  if (a.size() != b.size() || a.empty()) return 0;
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  return std::sqrt(sum / a.size());
}

double ReprojectionRms(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& vertices,
                       const std::vector<MeshObservation>& observations, const Eigen::Matrix3d& K,
                       double cap_px) {
  if (observations.empty()) return 0;
  double sum = 0;
  for (const auto& o : observations) {
    const Eigen::Vector3d p = K * PointOn(mesh, vertices, o);
    sum += std::min((p.head<2>() / p.z() - o.pixel).squaredNorm(), cap_px * cap_px);
  }
  return std::sqrt(sum / observations.size());
}

double IsometryRms(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& vertices) {
  const auto edges = MeshEdges(mesh);
  if (edges.empty()) return 0;
  double sum = 0;
  for (const auto& [a, b] : edges) {
    const double rest = (mesh.vertices[a] - mesh.vertices[b]).cast<double>().norm();
    const double now = (vertices[a] - vertices[b]).norm();
    sum += std::pow((now - rest) / rest, 2);
  }
  return std::sqrt(sum / edges.size());
}

void RefineOptions::Check() const {
  CheckPositive("RefineOptions", "huber_px", huber_px);
  CheckAtLeast("RefineOptions", "isometry_weight", isometry_weight, 0);
  CheckAtLeast("RefineOptions", "bending_weight", bending_weight, 0);
  CheckAtLeast("RefineOptions", "max_iterations", max_iterations, 1);
  CheckPositive("RefineOptions", "function_tolerance", function_tolerance);
  CheckAtLeast("RefineOptions", "focal_prior_weight", focal_prior_weight, 0);
}

void AddEdgeStrainEnergy(const TriMesh& mesh, std::vector<Eigen::Vector3d>& x, double weight,
                         double num_observations, ceres::Problem& problem) {
  const auto edges = MeshEdges(mesh);
  const double scale = std::sqrt(num_observations / std::max<size_t>(edges.size(), 1));
  for (const auto& [a, b] : edges) {
    const double rest = (mesh.vertices[a] - mesh.vertices[b]).cast<double>().norm();
    problem.AddResidualBlock(NewEdgeLengthCost(rest, weight * scale), nullptr, x[a].data(),
                             x[b].data());
  }
}

std::vector<Eigen::Vector3d> RefineShape(const TriMesh& mesh,
                                         const std::vector<Eigen::Vector3d>& initial,
                                         const std::vector<MeshObservation>& observations,
                                         const Eigen::Matrix3d& K, const RefineOptions& options,
                                         RefineReport* report) {
  return RefineVertices(
      mesh, initial, observations, K, options,
      [&](std::vector<Eigen::Vector3d>& x, double num_observations, ceres::Problem& problem) {
        AddEdgeStrainEnergy(mesh, x, options.isometry_weight, num_observations, problem);
      },
      report);
}

std::vector<Eigen::Vector3d> RefineVertices(const TriMesh& mesh,
                                            const std::vector<Eigen::Vector3d>& initial,
                                            const std::vector<MeshObservation>& observations,
                                            const Eigen::Matrix3d& K, const RefineOptions& options,
                                            const DeformationEnergy& energy, RefineReport* report) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3d> x = initial;
  ceres::Problem::Options owning;
  owning.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  // With the focal length free, the model's terms are built in camera coordinates in `terms`,
  // which lends them to `scaled`, in depth-scaled ones (AddDepthScaled); `scaled` outlives it.
  const bool depth_scaled = options.refine_focal;
  ceres::Problem scaled(owning);
  ceres::Problem::Options lending;
  lending.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  lending.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem terms(depth_scaled ? lending : owning);
  ceres::Problem& solved = depth_scaled ? scaled : terms;
  for (auto& v : x) solved.AddParameterBlock(v.data(), 3);
  double focal_scale = 1.0;
  solved.AddParameterBlock(&focal_scale, 1);
  // In depth-scaled coordinates the reprojection does not depend on s (its point's pixel is
  // fixed): it is the camera-frame one of the blocks at a constant unit scale, not wrapped.
  double unit_scale = 1.0;
  double* reprojection_scale = depth_scaled ? &unit_scale : &focal_scale;

  // Residual weights are per term, so the balance does not change with mesh density: each
  // family is normalised by its count relative to the number of observations.
  const auto edges = MeshEdges(mesh);
  const double n_obs = std::max<size_t>(observations.size(), 1);
  const double vertex_scale = std::sqrt(n_obs / std::max<size_t>(mesh.vertices.size(), 1));

  for (const MeshObservation& o : observations) {
    const auto& f = mesh.faces[o.face];
    solved.AddResidualBlock(NewReprojectionCost(o.barycentric, o.pixel, K),
                            new ceres::HuberLoss(options.huber_px), x[f[0]].data(), x[f[1]].data(),
                            x[f[2]].data(), reprojection_scale);
  }
  if (depth_scaled && !observations.empty()) solved.SetParameterBlockConstant(&unit_scale);
  if (depth_scaled) {
    for (auto& v : x) terms.AddParameterBlock(v.data(), 3);
    terms.AddParameterBlock(&focal_scale, 1);
  }
  energy(x, n_obs, terms);
  if (options.extra_energy) options.extra_energy(x, n_obs, terms);
  const double mean_edge = MeanEdgeLength(mesh, edges);
  const std::vector<std::vector<int>> neighbours = VertexNeighbours(mesh.vertices.size(), edges);
  if (options.bending_weight > 0 && mean_edge > 0) {
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      if (neighbours[i].size() < 3) continue;
      Eigen::Vector3d rest = mesh.vertices[i].cast<double>();
      for (int j : neighbours[i]) rest -= mesh.vertices[j].cast<double>() / neighbours[i].size();
      const double rest_norm = rest.norm() < 1e-6 * mean_edge ? 0.0 : rest.norm();
      std::vector<double*> blocks = {x[i].data()};
      for (int j : neighbours[i]) blocks.push_back(x[j].data());
      terms.AddResidualBlock(new LaplacianCost(static_cast<int>(neighbours[i].size()), rest_norm,
                                               options.bending_weight * vertex_scale / mean_edge),
                             nullptr, blocks);
    }
  }

  if (depth_scaled) AddDepthScaled(terms, x, &focal_scale, scaled);
  if (options.refine_focal) {
    // A weak prior keeps the focal length where the data say nothing (near-affine views).
    solved.AddResidualBlock(new ceres::AutoDiffCostFunction<FocalPriorCost, 1, 1>(
                                new FocalPriorCost(options.focal_prior_weight)),
                            nullptr, &focal_scale);
    solved.SetParameterLowerBound(&focal_scale, 0, 0.25);
    solved.SetParameterUpperBound(&focal_scale, 0, 4.0);
  } else {
    solved.SetParameterBlockConstant(&focal_scale);
  }

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = 1;  // objects are refined in parallel, one per thread
  solver.function_tolerance = options.function_tolerance;
  solver.parameter_tolerance = 1e-7;
  // The start is the analytical solution, close to the optimum: near Gauss-Newton steps
  // from the first iteration. Ceres' default radius (1e4) makes them gradient-like along the
  // weak depth direction, and a depth-scale error takes about twice the iterations (sft_test).
  solver.initial_trust_region_radius = 1e8;
  solver.logging_type =
      std::getenv("DEFRECON_CERES_REPORT") ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  solver.minimizer_progress_to_stdout = std::getenv("DEFRECON_CERES_REPORT") != nullptr;
  ceres::Solver::Summary summary;
  RefineReport r;
  r.initial_reprojection_rms_px = ReprojectionRms(mesh, initial, observations, K);
  ceres::Solve(solver, &solved, &summary);
  if (depth_scaled)
    for (auto& v : x) v.z() *= focal_scale;
  if (std::getenv("DEFRECON_CERES_REPORT"))
    std::fprintf(stderr, "%s\n", summary.FullReport().c_str());
  r.iterations = static_cast<int>(summary.iterations.size());
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.initial_cost = summary.initial_cost;
  r.final_cost = summary.final_cost;
  r.focal_scale = focal_scale;
  Eigen::Matrix3d K_refined = K;
  K_refined.topRows<2>().leftCols<2>() *= focal_scale;
  r.reprojection_rms_px = ReprojectionRms(mesh, x, observations, K_refined);
  r.isometry_rms = IsometryRms(mesh, x);
  r.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (report) *report = r;
  return x;
}

}  // namespace defrecon
