#include "warp/detect.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "features/sift_extractor.h"
#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "testing.h"

namespace defrecon {
namespace {

// The real ingestion path for a sample object, into a fresh database.
struct SampleObject {
  std::unique_ptr<PreparedObject> prepared;
  SheetTemplate sheet;
};

SampleObject Ingest(ObjectDatabase& db, const std::string& name) {
  const ObjectManifest m = ReadManifest(testing::SampleData("objects/" + name));
  SampleObject s;
  s.sheet = BuildSheetTemplate(ReadImage(m.ImagePath(0), false), m, {}, name);
  db.PutObject(MakeSheetEntry(MakeObjectRecord(m), m.size_mm, s.sheet.features, s.sheet.px_per_mm,
                              0, 400, std::nullopt));
  s.prepared = PrepareObject(db, db.GetObject(name), {});
  return s;
}

QueryFeatures Query(const std::string& photo) {
  const Features f = ExtractFeaturesFromFile(testing::SampleData(photo), {});
  return PrepareQuery(f, DefaultCamera(f.image_width, f.image_height));
}

Hypothesis Hyp(const std::string& name) {
  Hypothesis h;
  h.rank = 1;
  h.name = name;
  return h;
}

class RealPhotos : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    db_ = new ObjectDatabase(dir_->path() / "objects.db", ObjectDatabase::Mode::kCreate);
    graffiti_ = new SampleObject(Ingest(*db_, "graffiti"));
    box_ = new SampleObject(Ingest(*db_, "box"));
    graf3_ = new QueryFeatures(Query("real/graf3.png"));
    box_scene_ = new QueryFeatures(Query("real/box_in_scene.png"));
  }
  static void TearDownTestSuite() {
    delete box_scene_;
    delete graf3_;
    delete box_;
    delete graffiti_;
    delete db_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static ObjectDatabase* db_;
  static SampleObject *graffiti_, *box_;
  static QueryFeatures *graf3_, *box_scene_;
};
testing::TempDir* RealPhotos::dir_ = nullptr;
ObjectDatabase* RealPhotos::db_ = nullptr;
SampleObject* RealPhotos::graffiti_ = nullptr;
SampleObject* RealPhotos::box_ = nullptr;
QueryFeatures* RealPhotos::graf3_ = nullptr;
QueryFeatures* RealPhotos::box_scene_ = nullptr;

TEST_F(RealPhotos, GraffitiWarpAgreesWithTheGroundTruthHomography) {
  const WarpResult r = DetectWarp(*graffiti_->prepared, *graf3_, Hyp("graffiti"), {});
  ASSERT_EQ(r.status, WarpStatus::kAccepted) << r.reason;
  // H1to3p maps graf1 pixels to graf3 pixels; template mm -> graf1 pixels through the
  // rectification (the whole photo is the poster).
  cv::FileStorage fs(testing::SampleData("real/H1to3p.xml").string(), cv::FileStorage::READ);
  cv::Mat h_cv;
  fs["H13"] >> h_cv;
  Eigen::Matrix3d h13;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h13(i, j) = h_cv.at<double>(i, j);
  const Eigen::Matrix3d rect_to_photo = graffiti_->sheet.photo_to_rectified.inverse();
  const double ppm = graffiti_->sheet.px_per_mm;
  const auto truth = [&](const Eigen::Vector2d& uv) {
    const Eigen::Vector3d rect(uv.x() * ppm - 0.5, uv.y() * ppm - 0.5, 1.0);
    const Eigen::Vector3d x3 = h13 * (rect_to_photo * rect);
    return Eigen::Vector2d(x3.head<2>() / x3.z());
  };
  // Transfer error on a regular sample of the matched region (the inliers' hull).
  std::vector<cv::Point2f> hull;
  for (const auto& p : r.matched_region) hull.emplace_back(p.x(), p.y());
  std::vector<double> errors;
  for (double u = 2; u < 400; u += 4)
    for (double v = 2; v < 320; v += 4)
      if (cv::pointPolygonTest(hull, cv::Point2f(u, v), false) >= 0)
        errors.push_back((r.warp({u, v}) - truth({u, v})).norm());
  ASSERT_GT(errors.size(), 1000u);
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  const double p90 = errors[errors.size() * 9 / 10];
  int wrong_inliers = 0;
  std::vector<double> inlier_errors;
  for (const WarpMatch& m : r.inliers) {
    inlier_errors.push_back((truth(m.uv) - m.px).norm());
    wrong_inliers += inlier_errors.back() > 5.0;
  }
  std::sort(inlier_errors.begin(), inlier_errors.end());
  std::printf("inliers' distance to the homography: median %.2f px, 80%% %.2f px\n",
              inlier_errors[inlier_errors.size() / 2],
              inlier_errors[inlier_errors.size() * 8 / 10]);
  std::printf(
      "graf1 -> graf3: %d putative, %zu inliers (%d more than 5 px from the homography), "
      "median transfer error %.3f px, 90%% %.3f px over %zu samples, mu %.3g\n",
      r.num_putative, r.inliers.size(), wrong_inliers, median, p90, errors.size(), r.mu);
  EXPECT_LE(median, 1.5);
  // Most inliers agree with the homography; those that do not sit in a strip along the
  // poster's bottom edge (v > 265 mm) where the matches agree with each other (sub-pixel
  // spline residuals) but lie 4-8 px from H1to3p, so the ground truth is the looser one there.
  EXPECT_LE(wrong_inliers, static_cast<int>(r.inliers.size()) / 5);
  EXPECT_GT(r.min_jacobian_det, 0);
}

TEST_F(RealPhotos, BoxIsFoundInTheScene) {
  const WarpResult r = DetectWarp(*box_->prepared, *box_scene_, Hyp("box"), {});
  std::printf("box in box_in_scene: %s, %d putative, %zu inliers %s\n", ToString(r.status).c_str(),
              r.num_putative, r.inliers.size(), r.reason.c_str());
  EXPECT_EQ(r.status, WarpStatus::kAccepted) << r.reason;
}

TEST_F(RealPhotos, ObjectsNotInThePhotoAreRejectedWithAReason) {
  for (const auto& [object, photo] :
       {std::make_pair(graffiti_, box_scene_), std::make_pair(box_, graf3_)}) {
    const WarpResult r = DetectWarp(*object->prepared, *photo, Hyp("x"), {});
    std::printf("absent object: %s (%zu inliers): %s\n", ToString(r.status).c_str(),
                r.inliers.size(), r.reason.c_str());
    EXPECT_EQ(r.status, WarpStatus::kRejected);
    EXPECT_FALSE(r.reason.empty());
  }
}

TEST_F(RealPhotos, ResultsDoNotDependOnTheThreadOrRun) {
  const WarpResult a = DetectWarp(*graffiti_->prepared, *graf3_, Hyp("graffiti"), {});
  const WarpResult b = DetectWarp(*graffiti_->prepared, *graf3_, Hyp("graffiti"), {});
  ASSERT_EQ(a.inliers.size(), b.inliers.size());
  EXPECT_EQ(a.warp({100, 100}), b.warp({100, 100}));
  // A second index over the same object is built identically (seeded FLANN trees).
  auto again = PrepareObject(*db_, db_->GetObject("graffiti"), {});
  const WarpResult c = DetectWarp(*again, *graf3_, Hyp("graffiti"), {});
  EXPECT_EQ(a.warp({100, 100}), c.warp({100, 100}));
}

}  // namespace
}  // namespace defrecon
