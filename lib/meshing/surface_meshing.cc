// All CGAL code of the project lives in this one translation unit (compile time).
#include "meshing/surface_meshing.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/compute_normal.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/repair.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/LSCM_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>
#include <CGAL/jet_smooth_point_set.h>
#include <CGAL/remove_outliers.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>

#include "meshing/flattening.h"
#include "util/error.h"
#include "util/option_check.h"
#include "util/statistics.h"

namespace defrecon {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = Kernel::Point_3;
using Point2 = Kernel::Point_2;
using Mesh = CGAL::Surface_mesh<Point3>;
using VertexIndex = Mesh::Vertex_index;
using FaceIndex = Mesh::Face_index;
using HalfedgeIndex = Mesh::Halfedge_index;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMP = CGAL::Surface_mesh_parameterization;
using Soup = std::vector<std::vector<std::size_t>>;

double MinAngleDeg(const Point3& a, const Point3& b, const Point3& c) {
  const Point3* p[3] = {&a, &b, &c};
  double smallest = 180;
  for (int k = 0; k < 3; ++k) {
    const Kernel::Vector_3 u = *p[(k + 1) % 3] - *p[k], v = *p[(k + 2) % 3] - *p[k];
    const double cross = std::sqrt(CGAL::cross_product(u, v).squared_length());
    smallest = std::min(smallest, std::atan2(cross, u * v) * 180.0 / M_PI);
  }
  return smallest;
}

double MaxEdge(const Point3& a, const Point3& b, const Point3& c) {
  return std::sqrt(std::max(
      {CGAL::squared_distance(a, b), CGAL::squared_distance(b, c), CGAL::squared_distance(c, a)}));
}

TriMesh ToTriMesh(const Mesh& mesh) {
  TriMesh out;
  std::map<VertexIndex, int> index;
  for (VertexIndex v : mesh.vertices()) {
    index[v] = static_cast<int>(out.vertices.size());
    const Point3& p = mesh.point(v);
    out.vertices.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                              static_cast<float>(p.z()));
  }
  for (FaceIndex f : mesh.faces()) {
    Eigen::Vector3i face;
    int k = 0;
    for (VertexIndex v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) face[k++] = index[v];
    out.faces.push_back(face);
  }
  return out;
}

// Each face from its smallest vertex index (orientation kept), faces in lexicographic order:
// the remeshing's face order followed memory addresses (it changed with the length of the
// work folder's path), and everything downstream would follow it.
void SortFaces(TriMesh& mesh) {
  for (Eigen::Vector3i& f : mesh.faces) {
    int k = 0;
    if (f[1] < f[k]) k = 1;
    if (f[2] < f[k]) k = 2;
    f = Eigen::Vector3i(f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
  }
  std::sort(mesh.faces.begin(), mesh.faces.end(),
            [](const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
              return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
            });
}

Mesh ToSurfaceMesh(const TriMesh& in) {
  Mesh mesh;
  std::vector<VertexIndex> v;
  for (const Eigen::Vector3f& p : in.vertices)
    v.push_back(mesh.add_vertex(Point3(p.x(), p.y(), p.z())));
  for (const Eigen::Vector3i& f : in.faces)
    if (mesh.add_face(v[f[0]], v[f[1]], v[f[2]]) == Mesh::null_face())
      Fail("mesh", "faces", "not a manifold, consistently oriented triangle mesh");
  return mesh;
}

std::vector<HalfedgeIndex> BoundaryCycles(Mesh& mesh) {
  std::vector<HalfedgeIndex> cycles;
  PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
  return cycles;
}

double CycleLength(HalfedgeIndex h, const Mesh& mesh) {
  double length = 0;
  for (HalfedgeIndex e : CGAL::halfedges_around_face(h, mesh)) length += PMP::edge_length(e, mesh);
  return length;
}

// One boundary and Euler characteristic V - E + F = 1.
std::string DiskProblem(Mesh& mesh) {
  const size_t boundaries = BoundaryCycles(mesh).size();
  const long euler = static_cast<long>(mesh.number_of_vertices()) -
                     static_cast<long>(mesh.number_of_edges()) +
                     static_cast<long>(mesh.number_of_faces());
  if (boundaries == 1 && euler == 1) return "";
  return std::to_string(boundaries) + " boundaries and Euler characteristic " +
         std::to_string(euler) + " (a disk has 1 and 1)";
}

// A stray point the reconstruction kept makes a spike: an interior vertex far off the plane
// of its neighbours (the eval cushion had one 10 mm high where the median is 0.4 mm). Its
// concentrated curvature makes the conformal flattening shrink the faces around it 4x, so
// their metric, and the depths shape-from-template draws from it, go wrong. Such vertices
// move to their neighbours' centroid, a few passes, the smooth shape untouched.
int RemoveSpikes(Mesh& mesh, double factor) {
  if (!(factor > 0)) return 0;
  int moved = 0;
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<std::pair<VertexIndex, Point3>> centroids;
    std::vector<double> offsets;
    for (VertexIndex v : mesh.vertices()) {
      if (mesh.is_border(v)) continue;
      double x = 0, y = 0, z = 0;
      int n = 0;
      for (VertexIndex w : CGAL::vertices_around_target(mesh.halfedge(v), mesh)) {
        const Point3& q = mesh.point(w);
        x += q.x(), y += q.y(), z += q.z(), ++n;
      }
      if (n < 3) continue;
      const Point3 c(x / n, y / n, z / n);
      const Kernel::Vector_3 normal = PMP::compute_vertex_normal(v, mesh);
      offsets.push_back(std::abs((mesh.point(v) - c) * normal));
      centroids.emplace_back(v, c);
    }
    if (offsets.empty()) break;
    const double limit = factor * Median(offsets);
    int this_pass = 0;
    for (size_t i = 0; i < offsets.size(); ++i)
      if (offsets[i] > limit) {
        mesh.point(centroids[i].first) = centroids[i].second;
        ++this_pass;
      }
    moved += this_pass;
    if (this_pass == 0) break;
  }
  return moved;
}

}  // namespace

void SurfaceOptions::Check() const {
  const char* where = "SurfaceOptions";
  CheckAtLeast(where, "target_vertices", target_vertices, 4);
  CheckAtLeast(where, "min_points", min_points, 3);
  CheckAtLeast(where, "smoothing_neighbours", smoothing_neighbours, 0);
  CheckOption(outlier_percent >= 0 && outlier_percent < 100, where, "outlier_percent",
              "a percentage in [0, 100)", outlier_percent);
  CheckPositive(where, "max_edge_factor", max_edge_factor);
  CheckInRange(where, "min_angle_deg", min_angle_deg, 0, 60);
  CheckAtLeast(where, "remesh_iterations", remesh_iterations, 0);
  CheckAtLeast(where, "spike_factor", spike_factor, 0);
  CheckInRange(where, "min_points_on_surface", min_points_on_surface, 0, 1);
}

TriMesh ReconstructDiskSurface(const std::vector<Eigen::Vector3f>& input, const SurfaceOptions& o,
                               const std::string& where, SurfaceStats* stats_out) {
  o.Check();
  SurfaceStats stats;
  stats.input_points = input.size();
  if (static_cast<int>(input.size()) < o.min_points)
    Fail(where, "points",
         std::to_string(input.size()) + " points, at least " + std::to_string(o.min_points) +
             " needed for a surface");
  std::vector<Point3> points;
  for (const Eigen::Vector3f& p : input) points.emplace_back(p.x(), p.y(), p.z());
  // Sequential variants: the result must not depend on the thread count.
  if (o.outlier_percent > 0) {
    points.erase(CGAL::remove_outliers<CGAL::Sequential_tag>(
                     points, 12, CGAL::parameters::threshold_percent(o.outlier_percent)),
                 points.end());
  }
  if (o.smoothing_neighbours > 0)
    CGAL::jet_smooth_point_set<CGAL::Sequential_tag>(
        points, static_cast<unsigned int>(o.smoothing_neighbours));
  stats.used_points = points.size();

  std::vector<std::array<std::size_t, 3>> triangles;
  CGAL::advancing_front_surface_reconstruction(points.begin(), points.end(),
                                               std::back_inserter(triangles));
  stats.raw_faces = triangles.size();
  if (triangles.empty())
    Fail(where, "points", "too scattered for a surface: the reconstruction has no faces");

  // Long bridges and slivers go before the soup becomes a mesh.
  std::vector<double> edges;
  for (const auto& t : triangles)
    for (int k = 0; k < 3; ++k)
      edges.push_back(std::sqrt(CGAL::squared_distance(points[t[k]], points[t[(k + 1) % 3]])));
  std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
  const double median_edge = edges[edges.size() / 2];
  Soup soup;
  for (const auto& t : triangles) {
    const Point3 &a = points[t[0]], &b = points[t[1]], &c = points[t[2]];
    if (MaxEdge(a, b, c) > o.max_edge_factor * median_edge ||
        MinAngleDeg(a, b, c) < o.min_angle_deg) {
      ++stats.dropped_faces;
      continue;
    }
    soup.push_back({t[0], t[1], t[2]});
  }
  std::vector<Point3> soup_points = points;
  PMP::orient_polygon_soup(soup_points, soup);
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(soup_points, soup, mesh);
  PMP::duplicate_non_manifold_vertices(mesh);
  const size_t before = mesh.number_of_faces();
  PMP::keep_largest_connected_components(mesh, 1);
  // Points the reconstruction left out would count as vertices of the disk.
  PMP::remove_isolated_vertices(mesh);
  mesh.collect_garbage();
  stats.components_dropped_faces = before - mesh.number_of_faces();
  if (mesh.number_of_faces() == 0)
    Fail(where, "points", "too scattered for a surface: no face survives cleaning");

  // Every boundary but the longest is a hole in the sampling.
  std::vector<HalfedgeIndex> cycles = BoundaryCycles(mesh);
  if (cycles.empty())
    Fail(where, "points", "the surface is closed; a template needs an open, disk-like surface");
  std::sort(cycles.begin(), cycles.end(), [&](HalfedgeIndex a, HalfedgeIndex b) {
    return CycleLength(a, mesh) > CycleLength(b, mesh);
  });
  for (size_t i = 1; i < cycles.size(); ++i) {
    std::vector<FaceIndex> new_faces;
    std::vector<VertexIndex> new_vertices;
    PMP::triangulate_and_refine_hole(mesh, cycles[i], std::back_inserter(new_faces),
                                     std::back_inserter(new_vertices));
    ++stats.holes_filled;
  }
  const std::string problem = DiskProblem(mesh);
  if (!problem.empty())
    Fail(where, "points", "the reconstructed surface is not disk-like: " + problem);
  // Normals towards +z on the whole (the template frame has the cameras there).
  Kernel::Vector_3 normal_sum(0, 0, 0);
  for (FaceIndex f : mesh.faces())
    normal_sum = normal_sum + PMP::compute_face_normal(f, mesh) * PMP::face_area(f, mesh);
  if (normal_sum.z() < 0) PMP::reverse_face_orientations(mesh);

  // Edge length for the target count: a regular mesh has about 2 faces of sqrt(3)/4 L^2 per
  // vertex. One correction pass, as the boundary makes the estimate approximate.
  const double area = PMP::area(mesh);
  double length = std::sqrt(2.0 * area / (std::sqrt(3.0) * o.target_vertices));
  Mesh remeshed;
  for (int pass = 0; pass < 2; ++pass) {
    remeshed = mesh;
    PMP::isotropic_remeshing(remeshed.faces(), length, remeshed,
                             CGAL::parameters::number_of_iterations(o.remesh_iterations));
    remeshed.collect_garbage();
    length *= std::sqrt(static_cast<double>(remeshed.number_of_vertices()) / o.target_vertices);
  }
  stats.spikes_removed = RemoveSpikes(remeshed, o.spike_factor);
  const std::string remeshed_problem = DiskProblem(remeshed);
  if (!remeshed_problem.empty())
    Fail(where, "points", "remeshing broke the disk topology: " + remeshed_problem);
  TriMesh out = ToTriMesh(remeshed);
  SortFaces(out);
  stats.area = SurfaceArea(out);
  double edge_sum = 0;
  const auto mesh_edges = MeshEdges(out);
  for (const auto& [i, j] : mesh_edges) edge_sum += (out.vertices[i] - out.vertices[j]).norm();
  stats.mean_edge = mesh_edges.empty() ? 0 : edge_sum / static_cast<double>(mesh_edges.size());

  size_t near = 0;
  for (const ClosestPoint& c : ClosestPointsOnMesh(out, input))
    if (c.distance <= 2.0 * stats.mean_edge) ++near;
  stats.points_on_surface = static_cast<double>(near) / static_cast<double>(input.size());
  if (stats_out) *stats_out = stats;
  if (stats.points_on_surface < o.min_points_on_surface)
    Fail(where, "points",
         "too scattered for a surface: " +
             std::to_string(static_cast<int>(100 * stats.points_on_surface)) +
             "% of the points lie on the largest surface found, at least " +
             std::to_string(static_cast<int>(100 * o.min_points_on_surface)) + "% needed");
  return out;
}

void FlattenConformal(TriMesh* t, const std::string& where) {
  Mesh mesh = ToSurfaceMesh(*t);
  const std::string problem = DiskProblem(mesh);
  if (!problem.empty()) Fail(where, "mesh", "cannot flatten: " + problem);
  const HalfedgeIndex border = PMP::longest_border(mesh).first;
  auto uv_map = mesh.add_property_map<VertexIndex, Point2>("v:uv").first;
  const SMP::Error_code error =
      SMP::parameterize(mesh, SMP::LSCM_parameterizer_3<Mesh>(), border, uv_map);
  if (error != SMP::OK)
    Fail(where, "mesh", std::string("LSCM flattening failed: ") + SMP::get_error_message(error));
  // Vertex i of the Surface_mesh is vertex i of t (ToSurfaceMesh adds them in order).
  std::vector<Eigen::Vector2d> uv(t->NumVertices());
  for (VertexIndex v : mesh.vertices()) uv[v.idx()] = {uv_map[v].x(), uv_map[v].y()};

  // Principal axes of P, longest first, then equal area and the bounding box at the origin.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : uv) centre += p;
  centre /= static_cast<double>(uv.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : uv) cov += (p - centre) * (p - centre).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Matrix2d r;
  r.row(0) = eig.eigenvectors().col(1).transpose();
  r.row(1) = eig.eigenvectors().col(0).transpose();
  if (r.determinant() < 0) r.row(1) *= -1;
  for (auto& p : uv) p = r * (p - centre);
  t->uv.assign(uv.size(), Eigen::Vector2f::Zero());
  for (size_t i = 0; i < uv.size(); ++i) t->uv[i] = uv[i].cast<float>();
  // LSCM keeps orientation; T's faces seen from +z (the cameras' side) run counter-clockwise.
  // P takes the developable convention instead: (u, v) like image axes (v down), so a warp
  // P -> photo keeps det J > 0 where the surface faces the camera. That is P clockwise in
  // (u, v) with v up, i.e. mirrored against T's winding.
  double signed_area = 0;
  for (const Eigen::Vector3i& f : t->faces) {
    const Eigen::Vector2d a = uv[f[1]] - uv[f[0]], b = uv[f[2]] - uv[f[0]];
    signed_area += 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  const double scale = std::sqrt(SurfaceArea(*t) / std::abs(signed_area));
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300);
  for (auto& p : uv) {
    p *= scale;
    if (signed_area > 0) p.y() = -p.y();
    lo = lo.cwiseMin(p);
  }
  for (size_t i = 0; i < uv.size(); ++i) t->uv[i] = (uv[i] - lo).cast<float>();
}

std::vector<ClosestPoint> ClosestPointsOnMesh(const TriMesh& mesh,
                                              const std::vector<Eigen::Vector3f>& queries) {
  using Triangle = Kernel::Triangle_3;
  using Iterator = std::vector<Triangle>::const_iterator;
  using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
  std::vector<Triangle> triangles;
  auto point = [&](int i) {
    const Eigen::Vector3f& p = mesh.vertices[static_cast<size_t>(i)];
    return Point3(p.x(), p.y(), p.z());
  };
  for (const Eigen::Vector3i& f : mesh.faces)
    triangles.emplace_back(point(f[0]), point(f[1]), point(f[2]));
  std::vector<ClosestPoint> out(queries.size());
  if (triangles.empty()) return out;
  Tree tree(triangles.begin(), triangles.end());
  tree.accelerate_distance_queries();
  for (size_t i = 0; i < queries.size(); ++i) {
    const Point3 q(queries[i].x(), queries[i].y(), queries[i].z());
    const auto [closest, primitive] = tree.closest_point_and_primitive(q);
    const int face = static_cast<int>(primitive - triangles.begin());
    const Eigen::Vector3i& f = mesh.faces[static_cast<size_t>(face)];
    const Eigen::Vector3d c(closest.x(), closest.y(), closest.z());
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>(),
                          b = mesh.vertices[f[1]].cast<double>(),
                          d = mesh.vertices[f[2]].cast<double>();
    // Barycentric coordinates of the closest point (it lies in the triangle).
    const Eigen::Vector3d e0 = b - a, e1 = d - a, e2 = c - a;
    const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = e2.dot(e0),
                 d21 = e2.dot(e1), den = d00 * d11 - d01 * d01;
    double w1 = den > 0 ? (d11 * d20 - d01 * d21) / den : 0,
           w2 = den > 0 ? (d00 * d21 - d01 * d20) / den : 0;
    w1 = std::clamp(w1, 0.0, 1.0);
    w2 = std::clamp(w2, 0.0, 1.0 - w1);
    ClosestPoint& r = out[i];
    r.location.face = face;
    r.location.barycentric = Eigen::Vector3f(static_cast<float>(1 - w1 - w2),
                                             static_cast<float>(w1), static_cast<float>(w2));
    r.point = c.cast<float>();
    r.distance = static_cast<float>((c - queries[i].cast<double>()).norm());
  }
  return out;
}

}  // namespace defrecon
