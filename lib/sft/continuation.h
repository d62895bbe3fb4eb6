#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "geometry/mesh.h"

namespace defrecon {

// How the part of a shape that no match supports is continued from the part that is.
enum class Continuation {
  // The template's own shape T (or a given reference) moved rigidly onto the nearest
  // supported vertices: flat where the template is flat, whatever the observed part does at
  // its border.
  kTemplate,
  // The observed part's bending carried on: each unsupported vertex turns as far as the
  // surface's rotation, fitted linearly in the template coordinates over the supported patch
  // around the nearest supported vertex, says it has turned by then (a cylinder continues as the
  // same cylinder), and the
  // positions follow by integrating the template's edges turned that way (least squares, the
  // supported positions fixed). Lengths are kept to first order.
  kBending,
};

// The mode named "bending" or "template"; fails (defrecon::Error) naming --continuation.
Continuation ParseContinuation(const std::string& name);

struct ContinuationOptions {
  Continuation mode = Continuation::kBending;
  // Supported vertices, nearest in the template parameterization (geodesic for a developable
  // template), that an unsupported vertex follows.
  int neighbours = 24;
  // Supported vertices over which each supported vertex's own rotation is fitted.
  int rotation_neighbours = 12;
  // Supported vertices, around the nearest one, over which the rotation's trend is fitted
  // (twice `neighbours`: the border's rotations are the least certain; README, Deformation
  // models, gives what it was chosen on).
  int trend_neighbours = 48;
  // The continued rotation is at most this far (radians) from the patch's mean rotation: a
  // badly determined trend extrapolated across a wide gap must not roll the sheet up.
  double max_turn = 1.6;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// Vertices of `shape` not `supported` by matches (one flag per vertex) get positions
// continued from the supported ones (`options.mode`); supported vertices are unchanged. Where
// the warp has no matches its analytical depths are extrapolations that can lift a border
// 100 mm off the surface; the continuation replaces them. With fewer than 3 supported vertices
// the shape is returned unchanged. The shape moved and turned is `reference` (one position per
// vertex), the template T (`mesh.vertices`) when null: a sheet's fitted roll is a better guess
// than its flat template (ReconstructObject).
std::vector<Eigen::Vector3d> ContinueUnsupported(
    const TriMesh& mesh, const std::vector<Eigen::Vector3d>& shape,
    const std::vector<char>& supported, const ContinuationOptions& options = {},
    const std::vector<Eigen::Vector3d>* reference = nullptr);

}  // namespace defrecon
