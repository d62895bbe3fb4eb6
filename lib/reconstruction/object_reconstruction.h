#pragma once

#include <string>
#include <vector>

#include "geometry/camera.h"
#include "geometry/mesh.h"
#include "model/object_model.h"
#include "reconstruction/confidence.h"
#include "sft/continuation.h"
#include "sft/photometric.h"
#include "sft/refinement.h"
#include "sft/rolled_start.h"
#include "warp/warp_file.h"

namespace defrecon {

struct ReconstructionOptions {
  bool refine = true;
  RefineOptions refine_options;
  // Replaces refine_options.isometry_weight for a photo without calibration (camera source
  // "default"): a guessed K cannot make a real photo exactly isometric, and with stiff edges
  // the error goes into the reprojection (graf3: 8 px at weight 1000, 2.8 px at 100).
  double uncalibrated_isometry_weight = 100;
  // Replaces refine_options.function_tolerance where a weakly held unknown moves slowly, so
  // that stopping early leaves it off: the focal length of a photo without calibration, the
  // stretch of an extensible object (at 1e-3, measured at c2e56d6: make eval p14 0.094 against
  // 0.058% scale-aligned; focal set 8001 0.524 against 0.571 of the objects under 2%).
  double slow_function_tolerance = 1e-4;
  // A vertex is supported by the matches when at least `support_matches` inliers lie within
  // `support_radius_mm` of it in the template. Unsupported vertices start from a continuation
  // of the supported ones (ContinueUnsupported), not from the warp's extrapolation. A negative
  // radius uses the warp everywhere.
  double support_radius_mm = 15;
  int support_matches = 3;
  ContinuationOptions continuation;
  // Also pose the template rigidly (PnP on the inliers), refine from it too and keep whichever
  // refinement ends at the lower cost: an object that did not deform (most often a
  // non-developable one) is then its template, even where it has no matches.
  bool rigid_hypothesis = true;
  double rigid_max_rms_ratio = 5;  // rigid start tried when its RMS <= this x the analytic's
  // When set (one position per template vertex, camera frame), the only start refined: no
  // rigid pose, no roll. For continuation along a path of nearby problems (the focal length's
  // profile, FocalProfileMinimum in photo_reconstruction.cc), where each solution starts the
  // next.
  const std::vector<Eigen::Vector3d>* start_shape = nullptr;
  // Sheets (isometric or extensible, G = I): also the template rolled into the cylinder that
  // best explains the matches (PoseRolledTemplate), instead of the flat one when it
  // reprojects them better.
  bool rolled_start = true;
  RollSearchOptions roll_search;
  // ... and then the analytical start is refined only when its capped reprojection RMS is
  // within this factor of the rolled one's.
  double analytic_max_rms_ratio = 2;
  // When the refinement from a fitted roll (isometric sheets, calibrated photos) wins, the
  // unmatched part follows that roll, fitted rigidly onto the refined matched part around
  // each of its vertices, instead of `continuation`.
  bool roll_continuation = true;
  // The texture aligned with the photo after the refinement (PhotometricOptions::Applies says
  // for which objects; those with a texture, in calibrated photos).
  PhotometricOptions photometric;
  // Checks that turn a result into a rejection (recorded, never an error).
  double min_valid_fraction = 0.5;     // of vertices with a well-posed analytical depth
  double max_reprojection_rms_px = 8;  // after refinement
  // The model turning an accepted object's figures into its confidence and vertex quality;
  // null: the calibrated one (ConfidenceModel::Calibrated).
  const ConfidenceModel* confidence_model = nullptr;
  // Fails (defrecon::Error) naming the first option out of its range, refine_options' and
  // continuation's included.
  void Check() const;
};

struct ObjectReconstruction {
  bool accepted = false;
  std::string reason;                     // why it was rejected
  TriMesh mesh;                           // vertices in the camera frame (mm), uv = P
  std::vector<Eigen::Vector3d> analytic;  // the analytical solution (continued where unmatched)
  // The refined shape before the photometric stage (AlignObjectTexture starts from it); empty
  // when the reconstruction stopped before.
  std::vector<Eigen::Vector3d> shape_before_texture;
  int valid_vertices = 0;
  int supported_vertices = 0;  // supported by matches; the rest extended from the template
  double analytic_reprojection_rms_px = 0;
  double rigid_reprojection_rms_px = -1;  // of the rigid hypothesis; -1 when none was found
  // Where the refinement started: analytic, rigid or rolled.
  std::string initial_shape = "analytic";
  // The best rolled template found: its roll and its inliers' reprojection RMS (-1: none).
  struct Rolled {
    double direction_deg = 0, bend_deg = 0, reprojection_rms_px = -1;
  } rolled;
  DeformationKind deformation = DeformationKind::kIsometric;  // the model it was reconstructed with
  RefineReport refine;
  // The photometric stage: texture samples, those the shape showed the camera, its solve.
  struct Photometric {
    bool applied = false;
    int samples = 0, visible = 0, iterations = 0;
    int occluded = 0;  // samples the photo's other objects hide (ObjectPhotometry::occluders)
    double ms = 0;
  } photometric;
  // Accepted objects: what the confidence is computed from, and the confidence (the vertex
  // quality is also mesh.quality).
  ConfidenceFigures confidence_figures;
  ObjectConfidence confidence;
  // The analytical start; posing the rigid and rolled starts; the refinement.
  double analytic_ms = 0, pose_ms = 0, refine_ms = 0;
};

// What the photometric stage needs of one object in one photo.
struct ObjectPhotometry {
  const PhotometricImage* photo = nullptr;  // shared by the photo's objects
  cv::Mat texture;                          // the object's, grey
  double px_per_mm = 0;                     // texture pixels per unit of P
  Occluders occluders;                      // the photo's other objects, reconstructed
};

// Shape-from-template for one accepted warp with the object's deformation model (lib/sft
// deformation_model.h): the model's analytical solution at every template vertex (with the
// template metric G: identity when `face_metric` is empty), continued from the template
// where no inliers are near; then the model's refinement with the warp's inlier matches seen
// through their barycentric positions on the mesh, from that shape and from the template
// posed rigidly or, for a sheet, rolled, the lower final cost kept (a rigid object: its pose
// alone). `camera` is the photo's (the warp maps P to undistorted pixels, so K applies directly).
ObjectReconstruction ReconstructObject(const TriMesh& templ,
                                       const std::vector<Eigen::Vector3f>& face_metric,
                                       const ObjectFeatures& features, const WarpResult& warp,
                                       const Camera& camera, const ReconstructionOptions& options,
                                       const Deformation& deformation = {},
                                       const ObjectPhotometry* photometry = nullptr);

// The photometric stage of an object ReconstructObject reconstructed without one (from its
// shape_before_texture, the same arguments otherwise), then its checks and confidence again:
// what ReconstructObject would have given with `photometry`. For when the stage must wait for
// the photo's other objects (ObjectPhotometry::occluders). Nothing when it stopped before.
void AlignObjectTexture(const TriMesh& templ, const std::vector<Eigen::Vector3f>& face_metric,
                        const ObjectFeatures& features, const WarpResult& warp,
                        const Camera& camera, const ReconstructionOptions& options,
                        const Deformation& deformation, const ObjectPhotometry& photometry,
                        ObjectReconstruction* r);

}  // namespace defrecon
