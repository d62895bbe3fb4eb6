#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "features/features.h"
#include "geometry/camera.h"
#include "objectdb/object_database.h"
#include "recognition/hypotheses_file.h"
#include "warp/guided_matching.h"
#include "warp/matching.h"
#include "warp/outlier_rejection.h"
#include "warp/tps_warp.h"
#include "warp/warp_file.h"

namespace defrecon {

struct DetectOptions {
  MatchOptions match;
  RejectionOptions rejection;
  TpsFitOptions fit;
  GuidedMatchOptions guided;  // the second pass, near where the first warp puts features
  int grid_long_side = 8;     // spline centres along the template's longer side
  int min_inliers = 25;       // the seed's range is about 20-30
  // Hypotheses with fewer matches inside visual words (recognize) are rejected unmatched.
  // Word matches fall as the database grows (more descriptors compete in each leaf) while
  // inliers do not, so the bound is the check below's own: RejectionOptions::min_points
  // consistent ones.
  int min_word_matches = 8;
  // The word matches recognize found (Hypothesis::word_match_pairs) go through the outlier
  // rejection first; when fewer than RejectionOptions::min_points of them are consistent the
  // hypothesis is rejected unmatched. On sample_data/eval the false hypotheses kept 0 and the
  // true ones dozens, and matching a false one cost as much as a true one.
  bool verify_word_matches = true;
  int max_verified_word_matches = 256;  // evenly spaced among more: a yes needs only a few
  int fold_samples = 24;  // det J is checked on this many points per side of the region
  // A developable sheet never folds in the image where it is matched; a non-developable
  // surface seen obliquely does, just before its occluding contour, and LSCM may leave a few
  // flipped faces in P. Folds over more than this fraction of the region reject the warp.
  double max_fold_fraction = 0.0;  // developable objects
  double max_fold_fraction_non_developable = 0.05;
  // Fails (defrecon::Error) naming the first option out of its range, its parts' included.
  void Check() const;
};

// An object ready to be matched against any number of photos: its template features and
// its descriptor index, built once.
struct PreparedObject {
  ObjectRecord record;
  ObjectFeatures features;
  Eigen::Vector2d box_min = Eigen::Vector2d::Zero(), box_max = Eigen::Vector2d::Zero();
  std::unique_ptr<DescriptorIndex> index;
};
std::unique_ptr<PreparedObject> PrepareObject(const ObjectDatabase& db, const ObjectRecord& record,
                                              const MatchOptions& options);

// A photo's features with their positions undistorted once for all its hypotheses.
struct QueryFeatures {
  Features features;
  Camera camera;
  std::vector<Eigen::Vector2d> px, px_undistorted;
};
QueryFeatures PrepareQuery(Features features, const Camera& camera);

// Matching, outlier rejection, the warp and the acceptance tests for one hypothesis. A
// hypothesis failing a test is a rejected result with its reason, never an error.
WarpResult DetectWarp(const PreparedObject& object, const QueryFeatures& query,
                      const Hypothesis& hypothesis, const DetectOptions& options);

// Empty when the hypothesis is worth matching; else why not (too few word matches).
std::string ReasonNotToMatch(const Hypothesis& hypothesis, const DetectOptions& options);

// The result for a hypothesis that is not tried (its object is not in the database, or
// ReasonNotToMatch).
WarpResult RejectedHypothesis(const Hypothesis& hypothesis, int num_query_features,
                              const std::string& reason);

}  // namespace defrecon
