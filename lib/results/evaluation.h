#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "geometry/mesh.h"
#include "results/ground_truth.h"
#include "results/result_file.h"
#include "util/json_io.h"

namespace defrecon {

// Accuracy of one accepted object against the truth over the visible part of its template.
struct ObjectError {
  std::string image, name, kind;
  int vertices = 0;          // of the reconstructed mesh
  int visible_vertices = 0;  // those evaluated
  double rmse_mm = 0, median_mm = 0, max_mm = 0;
  double diagonal_mm = 0;  // of the template, for the relative figures
  // After the best scaling of the reconstruction about the camera centre, the scale s* (a
  // template of the wrong size, e.g. a stretched sheet, costs one scale): what is left is shape.
  double rmse_scale_aligned_mm = 0, scale = 1;
  // The rigid pose: centroid of the evaluated vertices against that of their true points, in
  // % of the latter's distance from the camera; rotation of the best rigid fit of the
  // vertices onto their true points (Kabsch).
  double centroid_error_percent = 0, rotation_error_deg = 0;
  // What reconstruct said of it (result.json confidence and verdict; -1 and "" when it said
  // nothing) and, per evaluated vertex with a quality in the mesh, (quality, error in % of the
  // diagonal); quality_spearman is the rank correlation of quality with minus the error.
  double confidence = -1;
  std::string verdict;
  std::vector<std::pair<float, float>> vertex_quality_error;
  double quality_spearman = 0;
  double rmse_percent() const { return diagonal_mm > 0 ? 100 * rmse_mm / diagonal_mm : 0; }
  double median_percent() const { return diagonal_mm > 0 ? 100 * median_mm / diagonal_mm : 0; }
  double rmse_scale_aligned_percent() const {
    return diagonal_mm > 0 ? 100 * rmse_scale_aligned_mm / diagonal_mm : 0;
  }
};

struct ImageEvaluation {
  std::string stem;
  int true_positives = 0, false_positives = 0, false_negatives = 0;
  std::vector<std::string> missed, spurious;
  std::vector<std::pair<std::string, double>> timings_ms;
};

struct Evaluation {
  std::vector<ImageEvaluation> images;
  std::vector<ObjectError> objects;
  int true_positives = 0, false_positives = 0, false_negatives = 0;
  double precision() const;
  double recall() const;
  // Mean per stage over the images that report it, in first-seen order: {stage, mean, count}.
  struct StageTime {
    std::string stage;
    double mean_ms = 0, total_ms = 0;
    int images = 0;
  };
  std::vector<StageTime> stages;
};

// How well the confidences tell good reconstructions from bad ones (objects with a
// confidence only): the share of those with relative RMSE > 2% marked doubtful (should be
// high), of those under 1% marked doubtful (should be low), and the rank correlation of vertex
// quality with minus the vertex error, over all vertices and per object (median).
struct ConfidenceEvaluation {
  int objects = 0;
  int bad = 0, bad_doubtful = 0;    // rmse > 2%
  int fair = 0, fair_doubtful = 0;  // 1-2%
  int good = 0, good_doubtful = 0;  // rmse < 1%
  int vertices = 0;
  double pooled_spearman = 0, median_object_spearman = 0;
};
ConfidenceEvaluation EvaluateConfidence(const Evaluation& e);

// Objects of the truth that count as present: in the database and at least this fraction of
// the template visible. A less visible object is neither required nor penalised.
constexpr double kMinVisibleFraction = 0.05;

// Error of one reconstructed mesh against a ground-truth object: developable, vertex (u, v)
// -> true 3D point; non-developable, distance to the true surface. Only vertices whose
// template point is visible count (for non-developable, the closest true point's). The
// scale s* is closed-form for developable objects (sum x.y / sum x.x over vertex x, true
// point y) and found by golden section over [0.8, 1.25] for non-developable ones (their true
// points move with s); the true points of the rigid figures are, for non-developable objects,
// the closest ones.
ObjectError EvaluateMesh(const GtObject& truth, const TriMesh& mesh);

// OUT/<stem>/ against GT/<stem>/ for every ground-truth folder under GT; a photo with no
// result folder is an error.
Evaluation EvaluateFolders(const std::filesystem::path& out, const std::filesystem::path& gt);

Json EvaluationToJson(const Evaluation& e);
std::string EvaluationTable(const Evaluation& e);

// The errors of the accepted objects in an evaluation file (EvaluationToJson, written by
// 'evaluate OUT GT --write-json'): what a report of the batch shows beside its objects.
struct EvaluatedError {
  double rmse_mm = 0, rmse_percent = 0, median_percent = 0;
  double rmse_scale_aligned_percent = 0;  // after the best scale about the camera centre
};

// Keyed by (photo stem, object name). Fails naming the file and the field for anything but
// such a file.
std::map<std::pair<std::string, std::string>, EvaluatedError> ReadEvaluationErrors(
    const std::filesystem::path& file);

}  // namespace defrecon
