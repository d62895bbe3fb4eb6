#include "warp/detect.h"

#include <Eigen/LU>
#include <algorithm>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "util/error.h"
#include "util/option_check.h"
#include "util/progress.h"

namespace defrecon {
namespace {

std::string Format(const char* format, double a, double b = 0, double c = 0, double d = 0) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, a, b, c, d);
  return buffer;
}

// Convex hull of the inliers in P, counter-clockwise in (u, v) axes.
std::vector<Eigen::Vector2d> Hull(const std::vector<WarpMatch>& inliers) {
  std::vector<cv::Point2f> points, hull;
  for (const WarpMatch& m : inliers)
    points.emplace_back(static_cast<float>(m.uv.x()), static_cast<float>(m.uv.y()));
  if (points.size() < 3) return {};
  cv::convexHull(points, hull, /*clockwise=*/false);
  std::vector<Eigen::Vector2d> h;
  for (const auto& p : hull) h.emplace_back(p.x, p.y);
  return h;
}

// The smallest det J over the matched region: the inliers themselves and a regular sample of
// the hull's inside. det J <= 0 is a fold-over (or a mirrored view); `folded` receives the
// fraction of probes where it happens.
double MinJacobianDet(const TpsWarp& warp, const std::vector<WarpMatch>& inliers,
                      const std::vector<Eigen::Vector2d>& hull, int samples, Eigen::Vector2d* where,
                      double* folded) {
  double best = std::numeric_limits<double>::infinity();
  int probes = 0, negative = 0;
  const auto probe = [&](const Eigen::Vector2d& p) {
    const double det = warp.Jacobian(p).determinant();
    ++probes;
    if (!(det > 0)) ++negative;
    if (det < best) {
      best = det;
      *where = p;
    }
  };
  for (const WarpMatch& m : inliers) probe(m.uv);
  if (hull.size() >= 3) {
    std::vector<cv::Point2f> contour;
    Eigen::Vector2d lo = hull[0], hi = hull[0];
    for (const auto& p : hull) {
      contour.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    for (int j = 0; j <= samples; ++j)
      for (int i = 0; i <= samples; ++i) {
        const Eigen::Vector2d p = lo + (hi - lo).cwiseProduct(Eigen::Vector2d(i, j) / samples);
        if (cv::pointPolygonTest(contour,
                                 cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y())),
                                 false) >= 0)
          probe(p);
      }
  }
  *folded = probes ? static_cast<double>(negative) / probes : 0.0;
  return best;
}

// The guided second pass (guided_matching.h) against the first fit, then the warp refitted
// with every match; a guided match the refit does not explain is dropped and the warp
// refitted once more. `r.inliers` and `fit` are updated, `r.num_guided` counts what was added.
void AddGuidedMatches(const PreparedObject& object, const QueryFeatures& query, const TpsGrid& grid,
                      const DetectOptions& options, WarpResult& r, TpsFit& fit) {
  std::vector<Eigen::Vector2d> template_uv;
  template_uv.reserve(object.features.size());
  for (const Keypoint& k : object.features.keypoints) template_uv.emplace_back(k.x, k.y);
  std::vector<WarpMatch> guided =
      GuidedMatches(fit.warp, template_uv, object.features.descriptors, query.px_undistorted,
                    query.features.descriptors, r.inliers, options.guided);
  if (guided.empty()) return;
  const auto refit = [&](const std::vector<WarpMatch>& extra) {
    std::vector<Eigen::Vector2d> uv, px;
    for (const std::vector<WarpMatch>* set :
         {static_cast<const std::vector<WarpMatch>*>(&r.inliers), &extra})
      for (const WarpMatch& m : *set) {
        uv.push_back(m.uv);
        px.push_back(m.px_undistorted);
      }
    return FitTps(grid, uv, px, options.fit);
  };
  TpsFit all = refit(guided);
  std::vector<WarpMatch> kept;
  for (WarpMatch& m : guided) {
    m.residual_px = (all.warp(m.uv) - m.px_undistorted).norm();
    if (m.residual_px <= options.guided.max_residual_px) kept.push_back(m);
  }
  if (kept.empty()) return;
  fit = kept.size() == guided.size() ? std::move(all) : refit(kept);
  for (WarpMatch& m : kept) m.px = query.px[static_cast<size_t>(m.query_feature)];
  r.num_guided = static_cast<int>(kept.size());
  r.inliers.insert(r.inliers.end(), kept.begin(), kept.end());
  for (WarpMatch& m : r.inliers) m.residual_px = (fit.warp(m.uv) - m.px_undistorted).norm();
}

}  // namespace

void DetectOptions::Check() const {
  match.Check();
  rejection.Check();
  fit.Check();
  guided.Check();
  const char* where = "DetectOptions";
  CheckAtLeast(where, "grid_long_side", grid_long_side, 2);
  CheckAtLeast(where, "min_inliers", min_inliers, 3);
  CheckAtLeast(where, "min_word_matches", min_word_matches, 0);
  CheckAtLeast(where, "max_verified_word_matches", max_verified_word_matches, 1);
  CheckAtLeast(where, "fold_samples", fold_samples, 1);
  CheckInRange(where, "max_fold_fraction", max_fold_fraction, 0, 1);
  CheckInRange(where, "max_fold_fraction_non_developable", max_fold_fraction_non_developable, 0, 1);
}

std::unique_ptr<PreparedObject> PrepareObject(const ObjectDatabase& db, const ObjectRecord& record,
                                              const MatchOptions& options) {
  auto o = std::make_unique<PreparedObject>();
  o->record = record;
  o->features = db.LoadFeatures(record.id);
  const TriMesh mesh = db.LoadMesh(record.id, nullptr);
  // The template's P box: the mesh's uv extent, else the features' (mm either way).
  bool first = true;
  const auto extend = [&](const Eigen::Vector2d& p) {
    o->box_min = first ? p : o->box_min.cwiseMin(p);
    o->box_max = first ? p : o->box_max.cwiseMax(p);
    first = false;
  };
  for (const auto& uv : mesh.uv) extend(uv.cast<double>());
  if (mesh.uv.empty())
    for (const auto& k : o->features.keypoints) extend(Eigen::Vector2d(k.x, k.y));
  if (o->features.size() >= 2)
    o->index = std::make_unique<DescriptorIndex>(o->features.descriptors, options);
  return o;
}

QueryFeatures PrepareQuery(Features features, const Camera& camera) {
  QueryFeatures q;
  q.features = std::move(features);
  q.camera = camera;
  q.px.reserve(q.features.size());
  for (const Keypoint& k : q.features.keypoints) q.px.emplace_back(k.x, k.y);
  q.px_undistorted = UndistortPixels(camera, q.px);
  return q;
}

std::string ReasonNotToMatch(const Hypothesis& hypothesis, const DetectOptions& options) {
  if (hypothesis.word_matches < 0 || hypothesis.word_matches >= options.min_word_matches) return "";
  return "only " + std::to_string(hypothesis.word_matches) +
         " matches inside visual words in recognize (need " +
         std::to_string(options.min_word_matches) + "); not matched";
}

WarpResult RejectedHypothesis(const Hypothesis& h, int num_query_features,
                              const std::string& reason) {
  WarpResult r;
  r.name = h.name;
  r.object_id = h.object_id;
  r.rank = h.rank;
  r.score = h.score;
  r.status = WarpStatus::kRejected;
  r.reason = reason;
  r.num_query_features = num_query_features;
  return r;
}

WarpResult DetectWarp(const PreparedObject& object, const QueryFeatures& query, const Hypothesis& h,
                      const DetectOptions& options) {
  options.Check();
  const Stopwatch total;
  WarpResult r = RejectedHypothesis(h, static_cast<int>(query.features.size()), "");
  r.object_id = object.record.id;
  r.box_min = object.box_min;
  r.box_max = object.box_max;
  r.num_object_features = static_cast<int>(object.features.size());
  const int need = std::max(options.min_inliers, 3);
  if (!object.index) {
    r.reason = "the object has fewer than 2 template features";
    return r;
  }
  if (!((object.box_max - object.box_min).minCoeff() > 0)) {
    r.reason = "the object's template parameterization has an empty bounding box";
    return r;
  }

  const TpsGrid grid = MakeTpsGrid(object.box_min, object.box_max, options.grid_long_side);
  if (options.verify_word_matches && !h.word_match_pairs.empty()) {
    const Stopwatch verify_time;
    std::vector<Eigen::Vector2d> uv, px;
    const size_t n = h.word_match_pairs.size();
    const size_t most = static_cast<size_t>(std::max(1, options.max_verified_word_matches));
    const size_t step = (n + most - 1) / most;  // >= 1 whenever there are pairs
    for (size_t i = 0; i < n; i += step) {
      const auto& [q, t] = h.word_match_pairs[i];
      if (q >= static_cast<int>(query.px_undistorted.size()) ||
          t >= static_cast<int>(object.features.size())) {
        r.reason = "word match (" + std::to_string(q) + ", " + std::to_string(t) +
                   ") names a feature the photo or the template does not have (rerun recognize)";
        return r;
      }
      const Keypoint& k = object.features.keypoints[t];
      uv.emplace_back(k.x, k.y);
      px.push_back(query.px_undistorted[q]);
    }
    const RejectionResult check = RejectOutliers(uv, px, grid, options.fit, options.rejection);
    r.timings_ms["verify_word_matches"] = verify_time.Ms();
    if (!check.has_fit) {
      const auto consistent = std::count(check.inlier.begin(), check.inlier.end(), true);
      r.reason = "only " + std::to_string(consistent) + " of its " + std::to_string(uv.size()) +
                 " matches inside visual words are geometrically consistent (need " +
                 std::to_string(options.rejection.min_points) + "); not matched";
      r.timings_ms["total"] = total.Ms();
      return r;
    }
  }

  const Stopwatch match_time;
  const std::vector<FeatureMatch> matches = object.index->Match(query.features.descriptors);
  r.timings_ms["match"] = match_time.Ms();
  r.num_putative = static_cast<int>(matches.size());
  std::vector<WarpMatch> all(matches.size());
  std::vector<Eigen::Vector2d> uv(matches.size()), px(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    WarpMatch& m = all[i];
    m.object_feature = matches[i].object;
    m.query_feature = matches[i].query;
    const Keypoint& k = object.features.keypoints[m.object_feature];
    m.uv = {k.x, k.y};
    m.px = query.px[m.query_feature];
    m.px_undistorted = query.px_undistorted[m.query_feature];
    uv[i] = m.uv;
    px[i] = m.px_undistorted;
  }
  if (r.num_putative < need) {
    r.reason = "only " + std::to_string(r.num_putative) + " matches pass the ratio test (need " +
               std::to_string(need) + ")";
    r.outliers = std::move(all);
    r.timings_ms["total"] = total.Ms();
    return r;
  }

  const Stopwatch reject_time;
  const RejectionResult rejection = RejectOutliers(uv, px, grid, options.fit, options.rejection);
  r.timings_ms["reject_and_fit"] = reject_time.Ms();
  for (size_t i = 0; i < all.size(); ++i) {
    all[i].residual_px = rejection.residuals_px[i];
    (rejection.inlier[i] ? r.inliers : r.outliers).push_back(all[i]);
  }
  if (!rejection.has_fit) {
    r.reason = "outlier rejection left too few consistent matches (" +
               std::to_string(r.inliers.size()) + " of " + std::to_string(r.num_putative) + ")";
    r.outliers.insert(r.outliers.end(), r.inliers.begin(), r.inliers.end());
    r.inliers.clear();
    r.timings_ms["total"] = total.Ms();
    return r;
  }
  TpsFit fit = rejection.fit;
  if (options.guided.enabled) {
    const Stopwatch guided_time;
    AddGuidedMatches(object, query, grid, options, r, fit);
    r.timings_ms["guided_matching"] = guided_time.Ms();
  }
  r.has_warp = true;
  r.warp = fit.warp;
  r.grid_nx = grid.nx;
  r.grid_ny = grid.ny;
  r.mu = fit.mu;
  r.smoothing = fit.method;
  r.cv_score_px2 = fit.cv_score;
  r.matched_region = Hull(r.inliers);
  Eigen::Vector2d fold_at = Eigen::Vector2d::Zero();
  double folded = 0;
  r.min_jacobian_det =
      MinJacobianDet(r.warp, r.inliers, r.matched_region, options.fold_samples, &fold_at, &folded);
  r.timings_ms["total"] = total.Ms();

  if (static_cast<int>(r.inliers.size()) < need) {
    r.reason = "only " + std::to_string(r.inliers.size()) + " inliers of " +
               std::to_string(r.num_putative) + " matches (need " + std::to_string(need) + ")";
  } else if (folded > (object.record.kind == ObjectKind::kNonDevelopable
                           ? options.max_fold_fraction_non_developable
                           : options.max_fold_fraction)) {
    r.reason = Format(
        "the warp folds over on %.1f%% of the matched region: det J = %.3g at "
        "(%.1f, %.1f) mm",
        100 * folded, r.min_jacobian_det, fold_at.x(), fold_at.y());
  } else {
    r.status = WarpStatus::kAccepted;
  }
  return r;
}

}  // namespace defrecon
