// detect-warp's figures on synth-scene photos: real SIFT matches of a bent poster rendered
// with exact ground truth (TrueImagePoint), 1280 x 720.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "features/sift_extractor.h"
#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "results/ground_truth.h"
#include "synthesis/scene.h"
#include "testing.h"
#include "util/files.h"
#include "util/statistics.h"
#include "warp/detect.h"

namespace defrecon {
namespace {

std::string Texture(const std::string& name) {
  return "\"" + testing::SampleData("textures/" + name).string() + "\"";
}

// Three photos of one 400 x 300 mm poster, bent more and more, over a cluttered background.
std::string SceneJson() {
  std::string photos;
  const char* instances[] = {
      R"({"object": "poster", "center_px": [640, 360], "depth_mm": 700, "rotation_deg": [10, 20, 0],
          "bend": {"direction_deg": 0, "curvature_per_mm": [0.002, 0.004]}})",
      R"({"object": "poster", "center_px": [600, 380], "depth_mm": 750, "rotation_deg": [-15, 10, 5],
          "bend": {"direction_deg": 20, "curvature_per_mm": [0.006, 0.003, 0.005]}})",
      R"({"object": "poster", "center_px": [680, 350], "depth_mm": 650, "rotation_deg": [5, -25, -5],
          "bend": {"direction_deg": 80, "curvature_per_mm": [0.004, -0.003]}})"};
  for (int i = 0; i < 3; ++i)
    photos += std::string(i ? "," : "") + R"({"stem": "p)" + std::to_string(i) +
              R"(", "width": 1280, "height": 720, "fx": 1400, "background": )" +
              Texture("home.jpg") + R"(, "instances": [)" + instances[i] + "]}";
  return R"({"seed": 3, "objects": [{"name": "poster", "kind": "developable", "texture": )" +
         Texture("building.jpg") + R"(, "size_mm": [400, 300]}], "photos": [)" + photos + "]}";
}

struct Photo {
  GroundTruth gt;
  QueryFeatures query;
};

class SyntheticScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    WriteFileAtomic(dir_->path() / "scene.json", SceneJson());
    const SceneSpec spec = ReadSceneSpec(dir_->path() / "scene.json");
    WriteObjectFolder(spec, spec.objects[0], dir_->path() / "objects");
    db_ = new ObjectDatabase(dir_->path() / "objects.db", ObjectDatabase::Mode::kCreate);
    const ObjectManifest m = ReadManifest(dir_->path() / "objects" / "poster");
    const SheetTemplate s = BuildSheetTemplate(ReadImage(m.ImagePath(0), false), m, {}, "poster");
    db_->PutObject(MakeSheetEntry(MakeObjectRecord(m), m.size_mm, s.features, s.px_per_mm, 0, 400,
                                  std::nullopt));
    poster_ = PrepareObject(*db_, db_->GetObject("poster"), {}).release();
    photos_ = new std::vector<Photo>;
    for (size_t i = 0; i < spec.photos.size(); ++i) {
      Photo p;
      p.gt = WritePhoto(spec, i, dir_->path() / "images", dir_->path() / "gt");
      const fs::path image = dir_->path() / "images" / p.gt.image;
      p.query = PrepareQuery(ExtractFeaturesFromFile(image, {}), p.gt.camera);
      photos_->push_back(std::move(p));
    }
  }
  static void TearDownTestSuite() {
    delete photos_;
    delete poster_;
    delete db_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static ObjectDatabase* db_;
  static PreparedObject* poster_;
  static std::vector<Photo>* photos_;
};
testing::TempDir* SyntheticScene::dir_ = nullptr;
ObjectDatabase* SyntheticScene::db_ = nullptr;
PreparedObject* SyntheticScene::poster_ = nullptr;
std::vector<Photo>* SyntheticScene::photos_ = nullptr;

// No data fails every bound below.
double MedianOrHuge(const std::vector<double>& v) { return v.empty() ? 1e9 : Median(v); }

TEST_F(SyntheticScene, WarpTransferErrorAndInlierPrecision) {
  Hypothesis h;
  h.name = "poster";
  for (const Photo& p : *photos_) {
    const WarpResult r = DetectWarp(*poster_, p.query, h, {});
    ASSERT_EQ(r.status, WarpStatus::kAccepted) << p.gt.image << ": " << r.reason;
    const GtObject& truth = *p.gt.Find("poster");
    // Transfer error of true template points over the visible part of the poster.
    std::vector<double> transfer;
    for (double u = 2.5; u < 400; u += 5)
      for (double v = 2.5; v < 300; v += 5)
        if (const auto x = TrueImagePoint(p.gt, truth, {u, v}))
          transfer.push_back((r.warp({u, v}) - *x).norm());
    int true_inliers = 0, true_putative = 0;
    for (const WarpMatch& m : r.inliers) {
      const auto x = TrueImagePoint(p.gt, truth, m.uv);
      true_inliers += x && (*x - m.px_undistorted).norm() <= 3.0;
    }
    for (const WarpMatch& m : r.outliers) {
      const auto x = TrueImagePoint(p.gt, truth, m.uv);
      true_putative += x && (*x - m.px_undistorted).norm() <= 3.0;
    }
    const double precision = static_cast<double>(true_inliers) / r.inliers.size();
    const double recall = static_cast<double>(true_inliers) / (true_inliers + true_putative);
    std::printf(
        "%s: %d putative, %zu inliers, precision %.4f recall %.4f (true = within 3 px), median "
        "transfer error %.3f px over %zu visible points, mu %.2g\n",
        p.gt.image.c_str(), r.num_putative, r.inliers.size(), precision, recall,
        MedianOrHuge(transfer), transfer.size(), r.mu);
    EXPECT_GT(transfer.size(), 2000u);
    EXPECT_LE(MedianOrHuge(transfer), 1.0);
    EXPECT_GE(precision, 0.99);
  }
}

TEST_F(SyntheticScene, OutlierRejectionOfTrueCorrespondencesWithInjectedOutliers) {
  Hypothesis h;
  h.name = "poster";
  std::printf("%-8s %8s %8s %10s %8s\n", "photo", "outliers", "matches", "precision", "recall");
  for (const Photo& p : *photos_) {
    const GtObject& truth = *p.gt.Find("poster");
    // The known true correspondences: the photo's putative matches within 1.5 px of the truth.
    const std::vector<FeatureMatch> matches = poster_->index->Match(p.query.features.descriptors);
    std::vector<Eigen::Vector2d> true_uv, true_px;
    for (const FeatureMatch& m : matches) {
      const Keypoint& k = poster_->features.keypoints[m.object];
      const Eigen::Vector2d uv(k.x, k.y);
      const auto x = TrueImagePoint(p.gt, truth, uv);
      if (x && (*x - p.query.px_undistorted[m.query]).norm() <= 1.5) {
        true_uv.push_back(uv);
        true_px.push_back(p.query.px_undistorted[m.query]);
      }
    }
    ASSERT_GE(true_uv.size(), 100u);
    for (double fraction : {0.3, 0.5, 0.7, 0.8}) {
      std::mt19937 rng(static_cast<unsigned>(1000 * fraction));
      std::uniform_real_distribution<double> u(0, 400), v(0, 300), x(0, 1280), y(0, 720);
      std::vector<Eigen::Vector2d> uv = true_uv, px = true_px;
      const size_t outliers =
          static_cast<size_t>(std::lround(true_uv.size() * fraction / (1.0 - fraction)));
      for (size_t i = 0; i < outliers; ++i) {
        uv.emplace_back(u(rng), v(rng));
        px.emplace_back(x(rng), y(rng));
      }
      const TpsGrid grid = MakeTpsGrid(poster_->box_min, poster_->box_max, 8);
      const RejectionResult r = RejectOutliers(uv, px, grid, {}, {});
      int tp = 0, fp = 0;
      for (size_t i = 0; i < uv.size(); ++i)
        if (r.inlier[i]) (i < true_uv.size() ? tp : fp)++;
      const double precision = tp + fp ? static_cast<double>(tp) / (tp + fp) : 0;
      const double recall = static_cast<double>(tp) / true_uv.size();
      std::printf("%-8s %7.0f%% %8zu %10.4f %8.4f\n", p.gt.image.c_str(), 100 * fraction, uv.size(),
                  precision, recall);
      if (fraction <= 0.5) {
        EXPECT_GE(precision, 0.99) << fraction;
        EXPECT_GE(recall, 0.90) << fraction;
      }
      EXPECT_GE(precision, 0.95) << fraction;
    }
  }
}

}  // namespace
}  // namespace defrecon
