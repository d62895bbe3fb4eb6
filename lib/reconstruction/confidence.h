#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "geometry/mesh.h"
#include "util/json_io.h"
#include "warp/warp_file.h"

namespace defrecon {

// How far a reconstruction can be trusted, from what the pipeline knows of it (no ground
// truth): per object a confidence, the calibrated probability that its relative RMSE is at
// most 2% of the template diagonal, and a verdict; per vertex a quality in [0, 1].
//
// The model is a logistic regression over the figures of ConfidenceFigures, fitted on
// synth-scene photos with ground truth by bench/calibrate_confidence.sh (make
// calibrate-confidence), which writes lib/reconstruction/confidence_model.json; the build
// embeds that file, so the tools need nothing at run time.

// The figures a confidence is computed from, in a fixed order of names.
struct ConfidenceFigures {
  std::vector<std::pair<std::string, double>> values;
  // Per vertex, the distance (template parameterization, in % of the diagonal) to the
  // nearest inlier match: the warp says nothing of a vertex far from every match.
  std::vector<float> support_distance_percent;
  double Get(const std::string& name) const;  // Fails naming an unknown figure
};

// What ReconstructObject knows once it has a shape: the template (T, P), the warp's inlier
// matches, the analytical and final shapes and where the rigid start was.
struct ConfidenceInputs {
  const TriMesh* templ = nullptr;
  const std::vector<WarpMatch>* inliers = nullptr;
  const std::vector<Eigen::Vector3d>* analytic = nullptr;  // may be empty (rigid model)
  const std::vector<Eigen::Vector3d>* final_shape = nullptr;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  int supported_vertices = 0;
  double reprojection_rms_px = 0;
  double rigid_reprojection_rms_px = -1;  // -1: no rigid pose
  double isometry_rms = 0;
  bool refine_converged = true;
};
ConfidenceFigures ComputeConfidenceFigures(const ConfidenceInputs& in);

struct ConfidenceModel {
  std::vector<std::string> features;
  std::vector<double> mean, scale, weights;  // standardised: (x - mean) / scale
  double bias = 0;
  double doubtful_below = 0.5;        // verdict threshold on the confidence
  double vertex_distance_scale = 10;  // % of the diagonal at which quality falls to 1/e
  Json provenance = Json::object();   // what it was calibrated on (kept as written)

  // Fails (defrecon::Error) naming `where` and the field when a figure is unknown, sizes
  // differ or a scale is not positive.
  static ConfidenceModel FromJson(const Json& j, const std::string& where);
  Json ToJson() const;
  // The model calibrated by make calibrate-confidence, embedded at build time.
  static const ConfidenceModel& Calibrated();
};

struct ObjectConfidence {
  double confidence = 0;  // in [0, 1]
  bool doubtful = true;
  std::vector<float> vertex_quality;  // per vertex, in [0, 1]
  const char* verdict() const { return doubtful ? "doubtful" : "good"; }
};
ObjectConfidence AssessConfidence(const ConfidenceFigures& figures, const ConfidenceModel& model);

// The figures' names, in the order of ComputeConfidenceFigures.
const std::vector<std::string>& ConfidenceFigureNames();

}  // namespace defrecon
