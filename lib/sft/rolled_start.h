#pragma once

#include <Eigen/Core>
#include <vector>

#include "geometry/mesh.h"
#include "sft/deformation_model.h"

namespace defrecon {

// A sheet's template rolled into a cylinder: its parameterization P bent about axes at
// `direction_rad` (of the bending direction in P) through P's centroid, by `bend_rad` in total
// over P's extent along that direction; an isometry of a developable template (G = I). Zero
// bend: P flat in z = 0.
std::vector<Eigen::Vector3d> RollTemplate(const TriMesh& templ, double direction_rad,
                                          double bend_rad);

struct RollSearchOptions {
  int directions = 8;  // bending directions over 180 degrees
  // Total bends tried, each with both signs (towards and away from the template's normal).
  std::vector<double> bends_deg = {20, 40, 70, 100, 140, 180};
  // Each roll is posed by EPnP on this many observations (evenly spread over the list) and
  // scored on them; the best `refined_hypotheses` then have their pose refined on all (on the
  // `fitted_observations` when fitted: the fit refines it again there).
  int sampled_observations = 60;
  int refined_hypotheses = 3;
  // The best then fitted continuously (direction, curvature and its slope, pose) on this many
  // observations for at most `fit_iterations` (0: not fitted).
  int fitted_observations = 200;
  int fit_iterations = 25;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct RolledPose {
  std::vector<Eigen::Vector3d> vertices;   // camera frame; empty when no roll could be posed
  double direction_deg = 0, bend_deg = 0;  // bend: the total turn across P
  double capped_rms_px = 0;                // ReprojectionRms capped at input.inlier_threshold_px
};

// The rolled template that, posed by PnP, best explains the observations: a start for the
// refinement of a sheet bent far, or matched over too little of it, for the analytical
// solution to be in the right basin (the flat template posed rigidly is the other such start).
// Deterministic: a fixed grid of directions and bends.
RolledPose PoseRolledTemplate(const SftInput& input, const RollSearchOptions& options = {});

}  // namespace defrecon
