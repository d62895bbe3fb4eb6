#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "warp/tps_warp.h"

namespace defrecon {

// Deformable outlier rejection: a surface bends, so no single homography holds;
// what holds is local smoothness.
enum class RejectionMethod {
  kNeighbourhood,        // LPM-style neighbourhood consistency only
  kRobustSpline,         // iterative robust thin-plate-spline fitting only
  kNeighbourhoodSpline,  // the first, then the second (the default: it measures best)
};
std::string ToString(RejectionMethod method);
// Fails naming `where` for anything but "neighbourhood", "spline", "neighbourhood+spline".
RejectionMethod ParseRejectionMethod(const std::string& text, const std::string& where);

struct RejectionOptions {
  RejectionMethod method = RejectionMethod::kNeighbourhoodSpline;
  // Neighbourhood consistency (Ma et al., IJCV 2019): a match is kept when at least
  // `min_shared` of its k nearest neighbours in the template are also among its k nearest in
  // the photo. Two rounds: the first on all matches, the second against the first's survivors.
  int k_first = 12;
  double min_shared_first = 0.25;
  int k_second = 8;
  double min_shared_second = 0.5;
  // Robust spline (Pizarro & Bartoli, IJCV 2012): fit with strong smoothing, drop matches
  // whose residual exceeds `mad_factor` robust sigmas (never below `min_threshold_px`),
  // relax the smoothing, repeat; the last fit's smoothing comes from cross-validation.
  std::vector<double> mu_schedule = {1e-2, 1e-3, 1e-4};
  int coarse_grid_long_side = 6;  // centres of the strongly smoothed early fits
  double mad_factor = 5.0;
  double min_threshold_px = 3.0;
  double max_threshold_px = 50.0;
  int final_passes = 4;  // re-classifications against the fine spline, at most
  int min_points = 8;    // fewer survivors: nothing is fitted
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

struct RejectionResult {
  std::vector<bool> inlier;          // per input match
  std::vector<double> residuals_px;  // |W(uv) - px| per input match (0 without a fit)
  bool has_fit = false;
  TpsFit fit;  // the final warp, fitted on the inliers
  double threshold_px = 0;
  int neighbourhood_kept = 0;  // survivors of the neighbourhood test (all when not run)
};

// `uv`: template points, `px`: undistorted photo points of the putative matches; `grid`: the
// final spline's centres. Deterministic.
RejectionResult RejectOutliers(const std::vector<Eigen::Vector2d>& uv,
                               const std::vector<Eigen::Vector2d>& px, const TpsGrid& grid,
                               const TpsFitOptions& fit_options, const RejectionOptions& options);

// The neighbourhood test alone: which matches it keeps.
std::vector<bool> NeighbourhoodConsistency(const std::vector<Eigen::Vector2d>& uv,
                                           const std::vector<Eigen::Vector2d>& px,
                                           const RejectionOptions& options);

}  // namespace defrecon
