#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "geometry/mesh.h"

namespace defrecon {

struct SurfaceOptions {
  int target_vertices = 400;      // of the remeshed template
  int min_points = 50;            // fewer points cannot make a surface
  int smoothing_neighbours = 16;  // jet smoothing of the points before meshing (0: none)
  double outlier_percent = 2.0;   // points with the farthest neighbours dropped first
  // Faces of the raw reconstruction with an edge longer than this many median edges, or an
  // angle below min_angle_deg, are dropped (long bridges over gaps, slivers).
  double max_edge_factor = 4.0;
  double min_angle_deg = 2.0;
  int remesh_iterations = 5;
  // Interior vertices farther than this many median offsets off their neighbours' plane are
  // spikes and move to their neighbours' centroid (0: keep them).
  double spike_factor = 6.0;
  // At least this fraction of the points must lie on the surface (within two mean edges).
  double min_points_on_surface = 0.5;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct SurfaceStats {
  size_t input_points = 0, used_points = 0;
  size_t raw_faces = 0, dropped_faces = 0, components_dropped_faces = 0;
  int holes_filled = 0;
  int spikes_removed = 0;
  double points_on_surface = 0;  // fraction of input points within two mean edges
  double area = 0;               // of T
  double mean_edge = 0;          // of the remeshed T
};

// CGAL advancing-front reconstruction of a point cloud sampling an open surface, cleaned to
// one disk-like component (largest component, no long or sliver faces, inner holes filled,
// one boundary, Euler characteristic 1) and remeshed isotropically to about
// `target_vertices`. Returns T (uv empty). Fails naming `where` when the points are too few or
// too scattered for such a surface.
TriMesh ReconstructDiskSurface(const std::vector<Eigen::Vector3f>& points,
                               const SurfaceOptions& options, const std::string& where,
                               SurfaceStats* stats);

// CGAL LSCM conformal flattening of a disk-like mesh into mesh->uv, scaled so that P has the
// area of T, rotated to its principal axes with its bounding box starting at (0, 0) and faces
// keeping T's orientation. Fails naming `where` when the mesh is not a topological disk.
void FlattenConformal(TriMesh* mesh, const std::string& where);

// The closest point of the mesh to each query point (CGAL AABB tree).
struct ClosestPoint {
  SurfacePoint location;
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  float distance = 0;
};
std::vector<ClosestPoint> ClosestPointsOnMesh(const TriMesh& mesh,
                                              const std::vector<Eigen::Vector3f>& queries);

}  // namespace defrecon
