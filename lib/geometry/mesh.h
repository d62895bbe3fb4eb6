#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace defrecon {

// A triangle mesh with a 3D position and a 2D parameterization per vertex. For a template,
// `vertices` is T and `uv` is P; for a result, `vertices` is the deformed shape.
struct TriMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector2f> uv;
  std::vector<Eigen::Vector3i> faces;
  // Per vertex, how far the result can be trusted, in [0, 1] (1: well supported); empty
  // when not computed (templates). Written as the PLY vertex property `quality`.
  std::vector<float> quality;

  size_t NumVertices() const { return vertices.size(); }
  size_t NumFaces() const { return faces.size(); }
};

// Regular triangulation of the rectangle [0, width] x [0, height] (millimetres) with about
// `spacing` between vertices; z = 0 and uv = (x, y), so P = T.
TriMesh MakeGridMesh(double width, double height, double spacing);

// The spacing that gives about `target_vertices` vertices on a width x height rectangle.
double GridSpacingFor(double width, double height, int target_vertices);

// A point of the mesh: its face and barycentric coordinates (summing to 1).
struct SurfacePoint {
  int face = -1;
  Eigen::Vector3f barycentric = Eigen::Vector3f::Zero();
};

// Finds the face of the uv-mesh containing a uv point, through a bucket grid over the
// faces' bounding boxes. A point just outside the mesh (within `tolerance`, in uv units)
// snaps to the nearest face; further out it is not found.
class UvLocator {
 public:
  explicit UvLocator(const TriMesh& mesh, double tolerance = 1e-3);
  std::optional<SurfacePoint> Locate(const Eigen::Vector2f& uv) const;

 private:
  const TriMesh& mesh_;
  double tolerance_;
  Eigen::Vector2f origin_;
  float cell_ = 1.0f;
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<int>> buckets_;
};

// Barycentric coordinates of p in the 2D triangle (a, b, c).
Eigen::Vector3f Barycentric2D(const Eigen::Vector2f& p, const Eigen::Vector2f& a,
                              const Eigen::Vector2f& b, const Eigen::Vector2f& c);

// Per face, (g11, g12, g22) of the metric G = J^T J of the affine map from the face's uv
// triangle to its 3D triangle: how the parameterization P stretches onto the template T.
// A face degenerate in uv keeps G = I.
std::vector<Eigen::Vector3f> FaceMetrics(const TriMesh& mesh);

double SurfaceArea(const TriMesh& mesh);  // of T
double UvArea(const TriMesh& mesh);       // of P, signed faces summed as absolute values

// Undirected edges, each once (i < j).
std::vector<std::pair<int, int>> MeshEdges(const TriMesh& mesh);
// Each vertex's neighbours along `edges` (MeshEdges), in their order.
std::vector<std::vector<int>> VertexNeighbours(size_t num_vertices,
                                               const std::vector<std::pair<int, int>>& edges);
// The mean length of `edges` (MeshEdges) on the mesh's vertices; 0 without edges.
double MeanEdgeLength(const TriMesh& mesh, const std::vector<std::pair<int, int>>& edges);
// The vertices in double precision.
std::vector<Eigen::Vector3d> VertexPositions(const TriMesh& mesh);

}  // namespace defrecon
