#include "warp/warp_file.h"

#include <gtest/gtest.h>

#include "testing.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

WarpResult SampleResult() {
  const TpsGrid grid = MakeTpsGrid({0, 0}, {400, 320}, 5);
  std::vector<Eigen::Vector2d> p, x;
  for (int i = 0; i < 40; ++i) {
    p.emplace_back(37 * i % 400, 7.3 * i);
    x.emplace_back(100 + 1.1 * p.back().x() + 0.001 * p.back().y() * p.back().y(),
                   50 + 0.9 * p.back().y() + 10 * std::sin(p.back().x() / 60));
  }
  const TpsFit fit = FitTps(grid, p, x, {});
  WarpResult r;
  r.name = "graffiti";
  r.object_id = 3;
  r.rank = 1;
  r.score = 0.25;
  r.status = WarpStatus::kAccepted;
  r.box_min = grid.box_min;
  r.box_max = grid.box_max;
  r.has_warp = true;
  r.warp = fit.warp;
  r.grid_nx = grid.nx;
  r.grid_ny = grid.ny;
  r.mu = fit.mu;
  r.smoothing = fit.method;
  r.cv_score_px2 = fit.cv_score;
  r.matched_region = {{0, 0}, {400, 0}, {400, 320}};
  r.min_jacobian_det = 0.8;
  r.num_query_features = 100;
  r.num_object_features = 50;
  r.num_putative = 45;
  WarpMatch m;
  m.object_feature = 4;
  m.query_feature = 99;
  m.uv = {1.5, 2.5};
  m.px = {10.25, 20.5};
  m.px_undistorted = {10.5, 20.75};
  m.residual_px = 0.3;
  r.inliers = {m};
  r.outliers = {m};
  r.timings_ms = {{"match", 1.5}};
  return r;
}

TEST(WarpFile, RoundTripsTheWarpExactly) {
  testing::TempDir dir;
  const WarpResult r = SampleResult();
  const auto path = WarpPath(dir.path(), r.name);
  EXPECT_EQ(path, dir.path() / "warps" / "graffiti.json");
  fs::create_directories(path.parent_path());
  WriteWarpFile(path, r);
  const WarpResult back = ReadWarpFile(path);
  EXPECT_EQ(back.name, "graffiti");
  EXPECT_EQ(back.status, WarpStatus::kAccepted);
  EXPECT_EQ(back.smoothing, SmoothingMethod::kLeaveOneOutCv);
  EXPECT_EQ(back.mu, r.mu);
  ASSERT_TRUE(back.has_warp);
  for (const Eigen::Vector2d& q : {Eigen::Vector2d(3, 4), Eigen::Vector2d(250, 190)}) {
    EXPECT_EQ(back.warp(q), r.warp(q));
    EXPECT_EQ(back.warp.Evaluate(q).hessians[1], r.warp.Evaluate(q).hessians[1]);
  }
  ASSERT_EQ(back.inliers.size(), 1u);
  EXPECT_EQ(back.inliers[0].query_feature, 99);
  EXPECT_EQ(back.inliers[0].px_undistorted, Eigen::Vector2d(10.5, 20.75));
  EXPECT_EQ(back.matched_region.size(), 3u);
  EXPECT_EQ(back.timings_ms.at("match"), 1.5);
}

TEST(WarpFile, RejectedWithoutWarpKeepsItsReason) {
  testing::TempDir dir;
  WarpResult r;
  r.name = "gone";
  r.reason = "object \"gone\" is not in the database";
  WriteWarpFile(dir / "gone.json", r);
  const WarpResult back = ReadWarpFile(dir / "gone.json");
  EXPECT_EQ(back.status, WarpStatus::kRejected);
  EXPECT_EQ(back.reason, r.reason);
  EXPECT_FALSE(back.has_warp);
}

TEST(WarpFile, BadFieldsAreNamed) {
  testing::TempDir dir;
  WriteWarpFile(dir / "a.json", SampleResult());
  Json j = ReadJsonFile(dir / "a.json");
  const auto expect_error = [&](Json bad, const std::string& field) {
    WriteJsonFile(dir / "b.json", bad);
    try {
      ReadWarpFile(dir / "b.json");
      ADD_FAILURE() << "no error for " << field;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("b.json"), std::string::npos) << e.what();
    }
  };
  Json bad = j;
  bad["status"] = "maybe";
  expect_error(bad, "status");
  bad = j;
  bad["warp"]["kernel_weights"].erase(0);
  expect_error(bad, "warp.kernel_weights");
  bad = j;
  bad["inliers"][0]["query_feature"] = 100;
  expect_error(bad, "inliers[0].query_feature");
  bad = j;
  bad["warp"].erase("smoothing");
  expect_error(bad, "warp.smoothing");
  bad = j;
  bad["format_version"] = 2;
  expect_error(bad, "format_version");
}

}  // namespace
}  // namespace defrecon
