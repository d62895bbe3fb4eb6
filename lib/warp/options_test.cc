#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "clustered_descriptors.h"
#include "option_checks.h"
#include "warp/detect.h"
#include "warp/matching.h"
#include "warp/outlier_rejection.h"
#include "warp/tps_warp.h"

namespace defrecon {
namespace {

using testing::ExpectRefused;

TEST(MatchOptions, CheckRefusesValuesOutOfRange) {
  ExpectRefused<MatchOptions>("ratio", [](MatchOptions& o) { o.ratio = 0; });
  ExpectRefused<MatchOptions>("ratio", [](MatchOptions& o) { o.ratio = 1.5; });
  ExpectRefused<MatchOptions>("trees", [](MatchOptions& o) { o.trees = 0; });
  ExpectRefused<MatchOptions>("leaf_size", [](MatchOptions& o) { o.leaf_size = 0; });
  ExpectRefused<MatchOptions>("checks", [](MatchOptions& o) { o.checks = 0; });
  // One leaf size for detect-warp's forest and the forest itself.
  EXPECT_EQ(MatchOptions().leaf_size, ForestOptions().leaf_size);
  // The index checks its options itself (benchmarks build it directly).
  std::mt19937 rng(1);
  MatchOptions bad;
  bad.ratio = 2;
  EXPECT_THROW(DescriptorIndex(ClusteredDescriptors(50, 5, 10, rng), bad), Error);
}

TEST(TpsFitOptions, CheckRefusesValuesOutOfRange) {
  ExpectRefused<TpsFitOptions>(
      "mu", [](TpsFitOptions& o) { o.mu = std::numeric_limits<double>::infinity(); });
  ExpectRefused<TpsFitOptions>("log10_mu_max", [](TpsFitOptions& o) { o.log10_mu_max = -10; });
}

TEST(RejectionOptions, CheckRefusesValuesOutOfRange) {
  using O = RejectionOptions;
  ExpectRefused<O>("k_first", [](O& o) { o.k_first = 0; });
  ExpectRefused<O>("min_shared_first", [](O& o) { o.min_shared_first = 1.5; });
  ExpectRefused<O>("k_second", [](O& o) { o.k_second = -1; });
  ExpectRefused<O>("min_shared_second", [](O& o) { o.min_shared_second = -0.1; });
  ExpectRefused<O>("mu_schedule", [](O& o) { o.mu_schedule = {1e-2, -1}; });
  ExpectRefused<O>("coarse_grid_long_side", [](O& o) { o.coarse_grid_long_side = 1; });
  ExpectRefused<O>("mad_factor", [](O& o) { o.mad_factor = 0; });
  ExpectRefused<O>("min_threshold_px", [](O& o) { o.min_threshold_px = -1; });
  ExpectRefused<O>("max_threshold_px", [](O& o) { o.max_threshold_px = 1; });
  ExpectRefused<O>("final_passes", [](O& o) { o.final_passes = -1; });
  ExpectRefused<O>("min_points", [](O& o) { o.min_points = 2; });
  const std::vector<Eigen::Vector2d> points = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  O bad;
  bad.k_first = 0;
  EXPECT_THROW(RejectOutliers(points, points, MakeTpsGrid({0, 0}, {1, 1}, 4), {}, bad), Error);
  EXPECT_THROW(NeighbourhoodConsistency(points, points, bad), Error);
}

TEST(DetectOptions, CheckRefusesValuesOutOfRangeAndChecksItsParts) {
  using O = DetectOptions;
  ExpectRefused<O>("grid_long_side", [](O& o) { o.grid_long_side = 1; });
  ExpectRefused<O>("min_inliers", [](O& o) { o.min_inliers = 2; });
  ExpectRefused<O>("min_word_matches", [](O& o) { o.min_word_matches = -1; });
  ExpectRefused<O>("max_verified_word_matches", [](O& o) { o.max_verified_word_matches = 0; });
  ExpectRefused<O>("fold_samples", [](O& o) { o.fold_samples = 0; });
  ExpectRefused<O>("max_fold_fraction", [](O& o) { o.max_fold_fraction = 2; });
  ExpectRefused<O>("max_fold_fraction_non_developable",
                   [](O& o) { o.max_fold_fraction_non_developable = -1; });
  ExpectRefused<O>("checks", [](O& o) { o.match.checks = 0; });
  ExpectRefused<O>("min_points", [](O& o) { o.rejection.min_points = 0; });
  ExpectRefused<O>("log10_mu_min", [](O& o) { o.fit.log10_mu_min = std::nan(""); });
}

}  // namespace
}  // namespace defrecon
