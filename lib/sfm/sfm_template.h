#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "features/sift_extractor.h"
#include "objects/manifest.h"
#include "objects/template_files.h"
#include "sfm/view_matching.h"

namespace defrecon {

struct SfmOptions {
  SiftOptions sift;
  std::string colmap = "colmap";  // executable name (PATH) or path
  ViewMatchOptions matching;      // the views' matches, verified by COLMAP
  // COLMAP's threads (verification and mapping). On one thread both were found deterministic
  // given the same matches (the templates' byte-for-byte test); COLMAP's RANSAC keeps one
  // random generator per thread, so more threads may not be. 0: TBB's current limit.
  int threads = 1;
  // Fewer registered views than max(3, ceil(fraction x views)) is a failure.
  double min_registered_fraction = 0.5;
  int min_points = 100;             // fewer 3D points is a failure
  double max_point_error_px = 4.0;  // points reprojecting worse are dropped
  // Quantiles the metric extent is measured between (PrincipalExtent's trim). Features crowd
  // an object's edges (its contrast with the background), so the uniform-density correction
  // of a wide trim overshoots and makes the template small; a narrow one still ignores the
  // few stray points (sfm_test's extent checks, and make eval's cushion).
  double extent_trim = 0.003;
  // The extent is measured on the points no coarser than this quantile of their features'
  // size. A blob straddling the object's edge against the background triangulates outside the
  // object by about its size, and low-texture objects have most of their coarse features
  // there. Against the ring of cameras, the low-texture cushions of seeds 9405 / 9501 came out
  // 0.56 / 1.81% small with every point, 0.26 / 0.55% without the coarsest tenth; the
  // textured ones of 9401-9404 moved by at most 0.09% (6acd148).
  double extent_size_quantile = 0.9;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// A non-developable object's template points, in millimetres, in the principal-axes frame of
// the points (origin at their centroid, x along the longest axis, z the least varying one,
// pointing towards the cameras).
struct SfmTemplate {
  std::vector<Eigen::Vector3f> points;
  // One feature per point: the mean of its observations' RootSIFT descriptors, renormalised;
  // keypoint x, y are 0 (the parameterization is made later), scale in millimetres.
  Features features;
  int views = 0;
  std::vector<std::string> registered;  // image names, as in the manifest
  double mean_reprojection_error_px = 0;
  size_t observations = 0;
  double mm_per_model_unit = 0;
  // template = mm_per_model_unit * rotation * (model - centroid)
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double features_ms = 0, matching_ms = 0, mapping_ms = 0;
};

// Features of every view -> COLMAP 3.8 database -> exhaustive matcher and mapper (CPU) ->
// the largest sparse model, scaled so that the points' principal-axes bounding box has
// `extent_mm` as its longest side. COLMAP's files (database.db, colmap.log, sparse/,
// sparse_txt/) go to `colmap_dir`, which must exist. Every failure names the manifest.
SfmTemplate BuildSfmTemplate(const ObjectManifest& manifest, const SfmOptions& options,
                             const std::filesystem::path& colmap_dir);

// Builds the template folder `dir` (WORK/<name>/: template.json from `description` plus the
// figures, features.feat, points.ply, colmap/) in a temporary sibling swapped in at the end,
// so a failure leaves any previous folder as it was. Returns a one-line summary.
std::string BuildSfmTemplateFolder(const ObjectManifest& manifest, const SfmOptions& options,
                                   const std::string& recipe, const std::filesystem::path& dir,
                                   TemplateDescription description);

// The longest side of the oriented bounding box of `points` and its frame: rows of `rotation`
// are the axes, longest first, right-handed; the third is the least-variance (normal)
// direction, the first two the sides of the smallest rectangle around the points in that plane.
// With `trim` > 0 the side is the range between the trim and 1 - trim quantiles along each axis
// over 1 - 2 trim, and the rectangle is the smallest so measured: exact for a uniformly covered
// box, and blind to the few stray points of a sparse SfM model (whose max-min range overshoots
// the object, and reconstructions come out that much too close).
double PrincipalExtent(const std::vector<Eigen::Vector3d>& points, Eigen::Matrix3d* rotation,
                       Eigen::Vector3d* centroid, double trim = 0.0);

// The mean of RootSIFT descriptors (unit L2 norm before COLMAP's 512x quantisation),
// renormalised and quantised again.
Eigen::Matrix<uint8_t, 1, kDescriptorDim> AverageRootSift(
    const std::vector<Eigen::Matrix<uint8_t, 1, kDescriptorDim>>& descriptors);

}  // namespace defrecon
