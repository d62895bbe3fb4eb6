#pragma once

#include <vector>

#include "features/features.h"
#include "warp/tps_warp.h"
#include "warp/warp_file.h"

namespace defrecon {

// A second matching pass guided by the first warp, as guided matching does in structure from
// motion (Hartley & Zisserman, "Multiple View Geometry", 2nd ed., section 4.7.2): each template
// feature the first pass left unmatched is searched among the photo features near where the
// warp puts it. The position does what the ratio test over the whole photo did, so the test is
// looser and only among the few features of the window; far or low-texture objects, whose
// descriptors are too weak for a photo-wide ratio test, get the support their area allows.
struct GuidedMatchOptions {
  // Off by default: on make eval it gains on some objects what it loses on others (README,
  // measured accuracy, gives the figures).
  bool enabled = false;
  double radius_px = 4;  // the window around the predicted position (undistorted pixels)
  // Nearest / second nearest descriptor distance among the photo features within twice the
  // radius (a lone one passes when it is as close as the first pass's inliers are).
  double ratio = 0.9;
  // The descriptor distance a guided match may have: this quantile of the first pass's
  // inliers' (a first pass on a hard photo sets a loose bound, on an easy one a tight one).
  double distance_quantile = 0.9;
  // After the refit with every match, a guided match further than this from the warp, or
  // than `mad_factor` robust sigmas of the first inliers' residuals, is dropped.
  double max_residual_px = 3;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The guided matches: template features (`template_uv`, `template_descriptors`) not in
// `inliers`, each with the photo feature (`photo_px` undistorted, `photo_descriptors`) found near
// W(uv) and used by no inlier; at most one per photo feature. Residuals are set against `warp`.
std::vector<WarpMatch> GuidedMatches(const TpsWarp& warp,
                                     const std::vector<Eigen::Vector2d>& template_uv,
                                     const Descriptors& template_descriptors,
                                     const std::vector<Eigen::Vector2d>& photo_px,
                                     const Descriptors& photo_descriptors,
                                     const std::vector<WarpMatch>& inliers,
                                     const GuidedMatchOptions& options);

}  // namespace defrecon
