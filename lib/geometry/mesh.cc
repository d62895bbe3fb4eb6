#include "geometry/mesh.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace defrecon {

double GridSpacingFor(double width, double height, int target_vertices) {
  // (W/s + 1)(H/s + 1) = n, solved for s.
  const double n = std::max(4, target_vertices);
  const double a = n - 1, b = -(width + height), c = -width * height;
  return (-b + std::sqrt(b * b - 4 * a * c)) / (2 * a);
}

TriMesh MakeGridMesh(double width, double height, double spacing) {
  const int nx = std::max(1, static_cast<int>(std::lround(width / spacing)));
  const int ny = std::max(1, static_cast<int>(std::lround(height / spacing)));
  TriMesh mesh;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const float u = static_cast<float>(width * i / nx);
      const float v = static_cast<float>(height * j / ny);
      mesh.vertices.emplace_back(u, v, 0.0f);
      mesh.uv.emplace_back(u, v);
    }
  }
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // Alternate the diagonal so the mesh has no preferred bending direction.
      if ((i + j) % 2 == 0) {
        mesh.faces.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
        mesh.faces.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
      } else {
        mesh.faces.emplace_back(id(i, j), id(i + 1, j), id(i, j + 1));
        mesh.faces.emplace_back(id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
      }
    }
  }
  return mesh;
}

Eigen::Vector3f Barycentric2D(const Eigen::Vector2f& p, const Eigen::Vector2f& a,
                              const Eigen::Vector2f& b, const Eigen::Vector2f& c) {
  const Eigen::Vector2f e0 = b - a, e1 = c - a, d = p - a;
  const float det = e0.x() * e1.y() - e0.y() * e1.x();
  if (std::abs(det) < 1e-20f) return {1.0f, 0.0f, 0.0f};
  const float l1 = (d.x() * e1.y() - d.y() * e1.x()) / det;
  const float l2 = (e0.x() * d.y() - e0.y() * d.x()) / det;
  return {1.0f - l1 - l2, l1, l2};
}

UvLocator::UvLocator(const TriMesh& mesh, double tolerance) : mesh_(mesh), tolerance_(tolerance) {
  Eigen::Vector2f lo = Eigen::Vector2f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector2f hi = -lo;
  for (const auto& p : mesh.uv) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (mesh.uv.empty()) lo = hi = Eigen::Vector2f::Zero();
  const Eigen::Vector2f extent = (hi - lo).cwiseMax(1e-6f);
  // About one face per bucket.
  const double area = extent.x() * extent.y();
  cell_ = static_cast<float>(std::sqrt(area / std::max<size_t>(1, mesh.faces.size())));
  cell_ = std::max(cell_, 1e-6f);
  origin_ = lo;
  nx_ = std::max(1, static_cast<int>(std::ceil(extent.x() / cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil(extent.y() / cell_)));
  buckets_.resize(static_cast<size_t>(nx_) * ny_);
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    Eigen::Vector2f flo = mesh.uv[mesh.faces[f][0]], fhi = flo;
    for (int k = 1; k < 3; ++k) {
      flo = flo.cwiseMin(mesh.uv[mesh.faces[f][k]]);
      fhi = fhi.cwiseMax(mesh.uv[mesh.faces[f][k]]);
    }
    const int i0 = std::clamp(static_cast<int>((flo.x() - origin_.x()) / cell_), 0, nx_ - 1);
    const int i1 = std::clamp(static_cast<int>((fhi.x() - origin_.x()) / cell_), 0, nx_ - 1);
    const int j0 = std::clamp(static_cast<int>((flo.y() - origin_.y()) / cell_), 0, ny_ - 1);
    const int j1 = std::clamp(static_cast<int>((fhi.y() - origin_.y()) / cell_), 0, ny_ - 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) buckets_[j * nx_ + i].push_back(static_cast<int>(f));
  }
}

std::optional<SurfacePoint> UvLocator::Locate(const Eigen::Vector2f& uv) const {
  const int ci = static_cast<int>(std::floor((uv.x() - origin_.x()) / cell_));
  const int cj = static_cast<int>(std::floor((uv.y() - origin_.y()) / cell_));
  SurfacePoint best;
  float best_outside = std::numeric_limits<float>::max();
  // The containing face is in the point's bucket; a neighbour ring catches snapping.
  for (int j = cj - 1; j <= cj + 1; ++j) {
    for (int i = ci - 1; i <= ci + 1; ++i) {
      if (i < 0 || j < 0 || i >= nx_ || j >= ny_) continue;
      for (int f : buckets_[j * nx_ + i]) {
        const Eigen::Vector3i& t = mesh_.faces[f];
        const Eigen::Vector3f b = Barycentric2D(uv, mesh_.uv[t[0]], mesh_.uv[t[1]], mesh_.uv[t[2]]);
        const float outside = std::max(0.0f, -b.minCoeff());
        if (outside < best_outside) {
          best_outside = outside;
          best.face = f;
          best.barycentric = b;
          if (outside == 0.0f) return best;
        }
      }
    }
  }
  if (best.face < 0) return std::nullopt;
  // Clamp onto the face and accept only if the snap distance is within tolerance.
  const Eigen::Vector3i& t = mesh_.faces[best.face];
  Eigen::Vector3f b = best.barycentric.cwiseMax(0.0f);
  b /= b.sum();
  const Eigen::Vector2f snapped =
      b[0] * mesh_.uv[t[0]] + b[1] * mesh_.uv[t[1]] + b[2] * mesh_.uv[t[2]];
  if ((snapped - uv).norm() > tolerance_) return std::nullopt;
  best.barycentric = b;
  return best;
}

std::vector<Eigen::Vector3f> FaceMetrics(const TriMesh& mesh) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) {
    Eigen::Matrix2d duv;
    duv.col(0) = (mesh.uv[f[1]] - mesh.uv[f[0]]).cast<double>();
    duv.col(1) = (mesh.uv[f[2]] - mesh.uv[f[0]]).cast<double>();
    Eigen::Matrix<double, 3, 2> dx;
    dx.col(0) = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cast<double>();
    dx.col(1) = (mesh.vertices[f[2]] - mesh.vertices[f[0]]).cast<double>();
    if (std::abs(duv.determinant()) < 1e-12) {
      out.emplace_back(1.0f, 0.0f, 1.0f);
      continue;
    }
    const Eigen::Matrix<double, 3, 2> J = dx * duv.inverse();
    const Eigen::Matrix2d G = J.transpose() * J;
    out.emplace_back(static_cast<float>(G(0, 0)), static_cast<float>(G(0, 1)),
                     static_cast<float>(G(1, 1)));
  }
  return out;
}

std::vector<std::pair<int, int>> MeshEdges(const TriMesh& mesh) {
  std::set<std::pair<int, int>> edges;
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      int a = f[k], b = f[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      edges.emplace(a, b);
    }
  }
  return {edges.begin(), edges.end()};
}

std::vector<std::vector<int>> VertexNeighbours(size_t num_vertices,
                                               const std::vector<std::pair<int, int>>& edges) {
  std::vector<std::vector<int>> neighbours(num_vertices);
  for (const auto& [a, b] : edges) {
    neighbours[a].push_back(b);
    neighbours[b].push_back(a);
  }
  return neighbours;
}

double MeanEdgeLength(const TriMesh& mesh, const std::vector<std::pair<int, int>>& edges) {
  double mean = 0;
  for (const auto& [a, b] : edges)
    mean += (mesh.vertices[a] - mesh.vertices[b]).cast<double>().norm() / edges.size();
  return mean;
}

std::vector<Eigen::Vector3d> VertexPositions(const TriMesh& mesh) {
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(mesh.vertices.size());
  for (const Eigen::Vector3f& v : mesh.vertices) positions.push_back(v.cast<double>());
  return positions;
}

double SurfaceArea(const TriMesh& mesh) {
  double area = 0;
  for (const Eigen::Vector3i& f : mesh.faces)
    area += 0.5 * (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                      .cast<double>()
                      .cross((mesh.vertices[f[2]] - mesh.vertices[f[0]]).cast<double>())
                      .norm();
  return area;
}

double UvArea(const TriMesh& mesh) {
  double area = 0;
  const auto lift = [](const Eigen::Vector2f& p) { return Eigen::Vector3d(p.x(), p.y(), 0.0); };
  for (const Eigen::Vector3i& f : mesh.faces)
    area +=
        0.5 * lift(mesh.uv[f[1]] - mesh.uv[f[0]]).cross(lift(mesh.uv[f[2]] - mesh.uv[f[0]])).norm();
  return area;
}

}  // namespace defrecon
