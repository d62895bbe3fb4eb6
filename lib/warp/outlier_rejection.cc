#include "warp/outlier_rejection.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"
#include "util/option_check.h"
#include "util/statistics.h"

namespace defrecon {
namespace {

// The k nearest of `points` (indices into it) to each query, itself excluded when the query
// is one of the points (`self[i]` its index there, or -1). Exact and deterministic (ties go to
// the lower index): points are bucketed in a uniform grid of about two per cell, and each
// query visits rings of cells outwards until the ring's distance exceeds its k-th nearest.
std::vector<std::vector<int>> KNearest(const std::vector<Eigen::Vector2d>& points,
                                       const std::vector<Eigen::Vector2d>& queries,
                                       const std::vector<int>& self, int k) {
  std::vector<std::vector<int>> result(queries.size());
  const int n = static_cast<int>(points.size());
  if (n == 0 || k <= 0) return result;
  Eigen::Vector2d lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d size = (hi - lo).cwiseMax(1e-9);
  // About two points a cell, and never more than 4n + 1 cells along a side (points on a line).
  const double cell = std::max(std::sqrt(size.x() * size.y() * 2.0 / n), size.maxCoeff() / (4 * n));
  const int nx = static_cast<int>(size.x() / cell) + 1, ny = static_cast<int>(size.y() / cell) + 1;
  // Cell coordinates on the unbounded lattice (a query may lie outside the points' box).
  const auto cell_of = [&](double x, double origin) {
    return static_cast<int>(std::clamp(std::floor((x - origin) / cell), -1e8, 1e8));
  };
  // Counting sort of the points into cells.
  std::vector<int> start(static_cast<size_t>(nx) * ny + 1, 0), order(n);
  std::vector<int> cell_index(n);
  for (int i = 0; i < n; ++i) {
    const int cx = std::min(cell_of(points[i].x(), lo.x()), nx - 1);
    const int cy = std::min(cell_of(points[i].y(), lo.y()), ny - 1);
    cell_index[i] = cy * nx + cx;
    ++start[cell_index[i] + 1];
  }
  for (size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (int i = 0; i < n; ++i) order[fill[cell_index[i]]++] = i;

  // Candidates (distance^2, index) of the rings seen so far; the k-th of them is found with
  // nth_element after each ring (cheaper than keeping a heap through every point).
  std::vector<std::pair<double, int>> seen;
  for (size_t qi = 0; qi < queries.size(); ++qi) {
    const Eigen::Vector2d& q = queries[qi];
    seen.clear();
    const auto visit = [&](int cx, int cy) {
      if (cx < 0 || cy < 0 || cx >= nx || cy >= ny) return;
      const int c = cy * nx + cx;
      for (int s = start[c]; s < start[c + 1]; ++s) {
        const int j = order[s];
        if (j != self[qi]) seen.emplace_back((points[j] - q).squaredNorm(), j);
      }
    };
    const int qx = cell_of(q.x(), lo.x()), qy = cell_of(q.y(), lo.y());
    // Rings out to the farthest cell. Once rings 0..r-1 are seen, every point not yet seen
    // lies outside their square of cells, at least `unseen` from q.
    const int last =
        std::max({std::abs(qx), std::abs(nx - 1 - qx), std::abs(qy), std::abs(ny - 1 - qy)});
    for (int r = 0; r <= last; ++r) {
      if (r > 0 && static_cast<int>(seen.size()) >= k) {
        std::nth_element(seen.begin(), seen.begin() + (k - 1), seen.end());
        const double unseen =
            std::min({q.x() - (lo.x() + (qx - r + 1) * cell), lo.x() + (qx + r) * cell - q.x(),
                      q.y() - (lo.y() + (qy - r + 1) * cell), lo.y() + (qy + r) * cell - q.y()});
        if (seen[k - 1].first <= unseen * unseen) break;
      }
      if (r == 0) {
        visit(qx, qy);
        continue;
      }
      for (int cx = qx - r; cx <= qx + r; ++cx) {
        visit(cx, qy - r);
        visit(cx, qy + r);
      }
      for (int cy = qy - r + 1; cy <= qy + r - 1; ++cy) {
        visit(qx - r, cy);
        visit(qx + r, cy);
      }
    }
    const size_t take = std::min(seen.size(), static_cast<size_t>(k));
    std::partial_sort(seen.begin(), seen.begin() + static_cast<std::ptrdiff_t>(take), seen.end());
    for (size_t t = 0; t < take; ++t) result[qi].push_back(seen[t].second);
  }
  return result;
}

// Fraction of a match's template neighbours that are also its photo neighbours.
std::vector<double> SharedNeighbours(const std::vector<Eigen::Vector2d>& uv,
                                     const std::vector<Eigen::Vector2d>& px,
                                     const std::vector<int>& reference, int k) {
  std::vector<Eigen::Vector2d> ref_uv, ref_px;
  std::vector<int> self(uv.size(), -1);
  for (size_t r = 0; r < reference.size(); ++r) {
    ref_uv.push_back(uv[reference[r]]);
    ref_px.push_back(px[reference[r]]);
    self[reference[r]] = static_cast<int>(r);
  }
  const auto near_uv = KNearest(ref_uv, uv, self, k);
  const auto near_px = KNearest(ref_px, px, self, k);
  std::vector<double> shared(uv.size(), 0.0);
  for (size_t i = 0; i < uv.size(); ++i) {
    if (near_uv[i].empty()) continue;
    int common = 0;
    for (int j : near_uv[i])
      common += std::find(near_px[i].begin(), near_px[i].end(), j) != near_px[i].end();
    shared[i] = static_cast<double>(common) / k;
  }
  return shared;
}

// Residual norms of 2D Gaussian noise follow a Rayleigh law: median = 1.1774 sigma.
double Threshold(const std::vector<double>& residuals, const std::vector<int>& set,
                 const RejectionOptions& o) {
  std::vector<double> r;
  for (int i : set) r.push_back(residuals[i]);
  const double sigma = Median(r) / 1.1774;
  return std::clamp(o.mad_factor * sigma, o.min_threshold_px, o.max_threshold_px);
}

}  // namespace

std::string ToString(RejectionMethod method) {
  switch (method) {
    case RejectionMethod::kNeighbourhood:
      return "neighbourhood";
    case RejectionMethod::kRobustSpline:
      return "spline";
    case RejectionMethod::kNeighbourhoodSpline:
      break;
  }
  return "neighbourhood+spline";
}

RejectionMethod ParseRejectionMethod(const std::string& text, const std::string& where) {
  for (auto m : {RejectionMethod::kNeighbourhood, RejectionMethod::kRobustSpline,
                 RejectionMethod::kNeighbourhoodSpline})
    if (text == ToString(m)) return m;
  Fail(where, "",
       "expected \"neighbourhood\", \"spline\" or \"neighbourhood+spline\", got \"" + text + "\"");
}

void RejectionOptions::Check() const {
  const char* where = "RejectionOptions";
  CheckAtLeast(where, "k_first", k_first, 1);
  CheckInRange(where, "min_shared_first", min_shared_first, 0, 1);
  CheckAtLeast(where, "k_second", k_second, 1);
  CheckInRange(where, "min_shared_second", min_shared_second, 0, 1);
  for (double mu : mu_schedule) CheckAtLeast(where, "mu_schedule", mu, 0);
  CheckAtLeast(where, "coarse_grid_long_side", coarse_grid_long_side, 2);
  CheckPositive(where, "mad_factor", mad_factor);
  CheckAtLeast(where, "min_threshold_px", min_threshold_px, 0);
  CheckAtLeast(where, "max_threshold_px", max_threshold_px, min_threshold_px);
  CheckAtLeast(where, "final_passes", final_passes, 0);
  CheckAtLeast(where, "min_points", min_points, 3);
}

std::vector<bool> NeighbourhoodConsistency(const std::vector<Eigen::Vector2d>& uv,
                                           const std::vector<Eigen::Vector2d>& px,
                                           const RejectionOptions& o) {
  o.Check();
  const int n = static_cast<int>(uv.size());
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  const std::vector<double> first = SharedNeighbours(uv, px, all, o.k_first);
  std::vector<int> survivors;
  for (int i = 0; i < n; ++i)
    if (first[i] >= o.min_shared_first - 1e-9) survivors.push_back(i);
  std::vector<bool> keep(n, false);
  if (static_cast<int>(survivors.size()) <= o.k_second) {
    for (int i : survivors) keep[i] = true;
    return keep;
  }
  // Second round against the cleaner set: every match is judged again, so an inlier the
  // first round dropped among many outliers comes back.
  const std::vector<double> second = SharedNeighbours(uv, px, survivors, o.k_second);
  for (int i = 0; i < n; ++i) keep[i] = second[i] >= o.min_shared_second - 1e-9;
  return keep;
}

RejectionResult RejectOutliers(const std::vector<Eigen::Vector2d>& uv,
                               const std::vector<Eigen::Vector2d>& px, const TpsGrid& grid,
                               const TpsFitOptions& fit_options, const RejectionOptions& o) {
  o.Check();
  fit_options.Check();
  if (uv.size() != px.size()) Fail("RejectOutliers", "matches", "expected paired points");
  const int n = static_cast<int>(uv.size());
  RejectionResult result;
  result.inlier.assign(n, false);
  result.residuals_px.assign(n, 0.0);

  std::vector<int> candidates;
  if (o.method == RejectionMethod::kRobustSpline) {
    for (int i = 0; i < n; ++i) candidates.push_back(i);
  } else {
    const std::vector<bool> keep = NeighbourhoodConsistency(uv, px, o);
    for (int i = 0; i < n; ++i)
      if (keep[i]) candidates.push_back(i);
  }
  result.neighbourhood_kept = static_cast<int>(candidates.size());
  if (o.method == RejectionMethod::kNeighbourhood) {
    for (int i : candidates) result.inlier[i] = true;
    if (static_cast<int>(candidates.size()) >= std::max(o.min_points, 3)) {
      const TpsDesign design(grid, uv);
      result.fit = design.Fit(px, candidates, fit_options);
      result.has_fit = true;
      result.residuals_px = design.Residuals(result.fit.warp, px);
    }
    return result;
  }
  if (static_cast<int>(candidates.size()) < o.min_points) return result;

  // Strong smoothing first: a near-affine fit is hard for outliers to bend.
  const TpsDesign coarse(MakeTpsGrid(grid.box_min, grid.box_max, o.coarse_grid_long_side), uv);
  std::vector<int> set = candidates;
  for (double mu : o.mu_schedule) {
    TpsFitOptions fixed = fit_options;
    fixed.mu = mu;
    const TpsFit fit = coarse.Fit(px, set, fixed);
    const std::vector<double> r = coarse.Residuals(fit.warp, px);
    const double threshold = Threshold(r, set, o);
    std::vector<int> next;
    for (int i : candidates)
      if (r[i] <= threshold) next.push_back(i);
    if (static_cast<int>(next.size()) < o.min_points) return result;
    set = std::move(next);
  }
  // The fine spline with cross-validated smoothing, then passes over every match (also
  // those the neighbourhood test dropped) against it until the inliers settle: matches the
  // stiff early fits dropped where the surface bends most come back.
  // Cross-validation picks mu on the first pass; the re-classifications keep it.
  const TpsDesign fine(grid, uv);
  std::vector<int> final_set = set;
  double threshold = 0;
  TpsFitOptions pass_options = fit_options;
  SmoothingMethod chosen_by = SmoothingMethod::kFixed;
  TpsFit fit;
  std::vector<double> r;
  bool settled = false;
  for (int pass = 0; pass < o.final_passes && !settled; ++pass) {
    fit = fine.Fit(px, final_set, pass_options);
    if (pass == 0) {
      pass_options.mu = fit.mu;
      chosen_by = fit.method;
    }
    r = fine.Residuals(fit.warp, px);
    threshold = Threshold(r, final_set, o);
    std::vector<int> next;
    for (int i = 0; i < n; ++i)
      if (r[i] <= threshold) next.push_back(i);
    if (static_cast<int>(next.size()) < o.min_points) return result;
    settled = next == final_set;
    final_set = std::move(next);
  }
  // Settled: the last fit is already the one on the final inliers. Otherwise one more, with
  // the smoothing the first pass cross-validated.
  if (!settled) {
    fit = fine.Fit(px, final_set, pass_options);
    r = fine.Residuals(fit.warp, px);
  }
  result.fit = std::move(fit);
  result.fit.method = chosen_by;
  result.has_fit = true;
  result.threshold_px = threshold;
  result.residuals_px = std::move(r);
  for (int i : final_set) result.inlier[i] = true;
  return result;
}

}  // namespace defrecon
