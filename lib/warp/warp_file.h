#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "warp/tps_warp.h"

namespace defrecon {

// OUT/<stem>/warps/<name>.json, written by detect-warp and read by reconstruct
// (schemas/warp.schema.json). The one place that reads or writes it.
inline constexpr int kWarpFormatVersion = 1;

// A match between a template feature and a photo feature.
struct WarpMatch {
  int object_feature = -1;  // index into ObjectDatabase::LoadFeatures(object_id)
  int query_feature = -1;   // index into the photo's features.feat
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();              // template P (mm)
  Eigen::Vector2d px = Eigen::Vector2d::Zero();              // photo pixels as detected
  Eigen::Vector2d px_undistorted = Eigen::Vector2d::Zero();  // distortion removed, pixels
  double residual_px = 0;  // |W(uv) - px_undistorted|; 0 when there is no warp
};

enum class WarpStatus { kAccepted, kRejected };
std::string ToString(WarpStatus status);

// The outcome of one hypothesis. A rejected hypothesis may still carry a warp and matches
// (e.g. rejected for a fold-over), or none (object absent, too few matches).
struct WarpResult {
  std::string name;
  int64_t object_id = 0;
  int rank = 0;
  double score = 0;  // recognition score of the hypothesis
  WarpStatus status = WarpStatus::kRejected;
  std::string reason;  // why it was rejected; empty when accepted

  // The template's parameterization bounding box (mm) the centres' grid covers.
  Eigen::Vector2d box_min = Eigen::Vector2d::Zero(), box_max = Eigen::Vector2d::Zero();
  bool has_warp = false;
  // W: P (mm) -> UNDISTORTED photo pixels, so reconstruct can apply K^-1 directly.
  TpsWarp warp;
  int grid_nx = 0, grid_ny = 0;
  double mu = 0;
  SmoothingMethod smoothing = SmoothingMethod::kFixed;
  double cv_score_px2 = 0;
  // Convex hull of the inliers in P (mm), counter-clockwise: the region the warp is fitted on.
  std::vector<Eigen::Vector2d> matched_region;
  double min_jacobian_det = 0;  // over the matched region (px/mm squared)

  int num_query_features = 0;
  int num_object_features = 0;
  int num_putative = 0;  // matches passing the ratio test
  int num_guided = 0;    // inliers added by the guided second pass (among `inliers`)
  std::vector<WarpMatch> inliers, outliers;
  std::map<std::string, double> timings_ms;
};

void WriteWarpFile(const std::filesystem::path& path, const WarpResult& result);
// Validates every field; errors name the file and the field.
WarpResult ReadWarpFile(const std::filesystem::path& path);
// OUT/<stem>/warps/<name>.json, and its name within warps/.
std::filesystem::path WarpPath(const std::filesystem::path& stem_dir, const std::string& name);
std::string WarpFileName(const std::string& name);
// OUT/<stem>/warps/ replaced as a whole by one file per result.
void WriteWarpFolder(const std::filesystem::path& stem_dir, const std::vector<WarpResult>& results);

}  // namespace defrecon
