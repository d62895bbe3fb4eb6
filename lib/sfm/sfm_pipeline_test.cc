// End to end on views rendered with exact ground truth: COLMAP, meshing, flattening, and the
// template measured against the true surface. Small views so that it runs in seconds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>

#include "meshing/surface_entry.h"
#include "sfm/sfm_template.h"
#include "sfm/sparse_model.h"
#include "sfm/template_accuracy.h"
#include "synthesis/scene.h"
#include "testing.h"
#include "util/error.h"

namespace defrecon {
namespace {

using testing::TempDir;

SceneObject BumpObject(int views) {
  SceneObject o;
  o.name = "bump";
  o.kind = "non-developable";
  o.material = "cloth";
  o.texture = testing::SampleData("textures/baboon.jpg");
  o.size_mm = {240, 180};
  o.bumps = {{{120, 90}, 38, 55}, {{60, 60}, 12, 25}, {{185, 125}, -8, 30}};
  o.views.count = views;
  o.views.width = 512;
  o.views.height = 384;
  o.views.fx = 450;
  o.views.elevation_deg = 40;
  return o;
}

// The template's metric scale against an independent truth: the registered cameras, mapped
// into the template frame, lie as far apart as synth-scene placed them (ViewRingCentres).
// Template distance over true distance, averaged over every pair of registered views.
double MetricScaleAgainstTheRing(const SfmTemplate& t, const std::filesystem::path& model_dir,
                                 const ViewRingSpec& ring, double extent_mm) {
  const SparseModel model = ReadSparseModelText(model_dir);
  const std::vector<Eigen::Vector3d> truth = ViewRingCentres(ring, extent_mm);
  std::vector<int> view;                // index in the ring
  std::vector<Eigen::Vector3d> centre;  // in mm, template axes
  for (const auto& [id, image] : model.images) {
    view.push_back(std::stoi(image.name.substr(5, 2)));
    centre.push_back(t.mm_per_model_unit * (image.Centre() - t.centroid));
  }
  double ratio_sum = 0;
  int pairs = 0;
  for (size_t a = 0; a < view.size(); ++a)
    for (size_t b = a + 1; b < view.size(); ++b) {
      ratio_sum += (centre[a] - centre[b]).norm() / (truth[view[a]] - truth[view[b]]).norm();
      ++pairs;
    }
  EXPECT_GT(pairs, 10);
  return pairs ? ratio_sum / pairs : 0;
}

TEST(SfmPipeline, RenderedHeightfieldRegistersAndMatchesTheTrueSurface) {
  TempDir dir;
  SceneSpec spec;
  spec.file = dir / "scene.json";
  spec.seed = 3;
  spec.objects = {BumpObject(8)};
  WriteObjectFolder(spec, spec.objects[0], dir / "objects");
  const ObjectManifest m = ReadManifest(dir / "objects" / "bump");
  ASSERT_GT(m.extent_mm, 0);
  SfmOptions o;
  o.sift.max_features = 3000;
  std::filesystem::create_directories(dir / "colmap");
  const SfmTemplate t = BuildSfmTemplate(m, o, dir / "colmap");
  EXPECT_GE(t.registered.size(), 0.9 * 8);
  EXPECT_LT(t.mean_reprojection_error_px, 1.0);
  EXPECT_EQ(t.points.size(), t.features.size());
  const double scale = MetricScaleAgainstTheRing(t, dir / "colmap" / "sparse_txt",
                                                 spec.objects[0].views, m.extent_mm);
  std::printf("bump: metric scale of the template %.4f of the truth (camera distances)\n", scale);
  // 800 points at 512 px: 0.9931 with the smallest rectangle around every point (57967ea),
  // 0.93 with the covariance axes and max - min.
  EXPECT_NEAR(scale, 1.0, 0.01);

  ObjectRecord record = MakeObjectRecord(m);
  SurfaceOptions so;
  so.target_vertices = 300;
  SurfaceEntryStats stats;
  const ObjectEntry e = MakeSurfaceEntry(record, t.points, t.features, so, 2.0, "bump", &stats);
  const TemplateAccuracy a = MeasureTemplateAccuracy(
      e.mesh, SurfaceModel::Heightfield(BumpObject(8).size_mm, BumpObject(8).bumps));
  EXPECT_LT(a.rmse_mm, 0.01 * m.extent_mm) << a.rmse_mm << " mm of " << m.extent_mm;
  EXPECT_LT(stats.flattening.mean_angle_deg, 3.0);
  EXPECT_GT(stats.features_located, 0.9 * t.points.size());
  std::printf(
      "bump: %zu of 8 views, %.2f px, %zu points; T RMSE %.3f mm (%.2f%% of %.1f mm), "
      "angle distortion %.2f deg, area distortion %.3f\n",
      t.registered.size(), t.mean_reprojection_error_px, t.points.size(), a.rmse_mm,
      100 * a.rmse_mm / m.extent_mm, m.extent_mm, stats.flattening.mean_angle_deg,
      stats.flattening.mean_area);
}

// Cushions ingested with the product's options (14 views at 1024 x 768) have their true size:
// make eval's, and a low-texture one (hard set 9501's), whose coarse features crowd its
// edges. Against 57967ea, which matched extent_mm along the smallest rectangle around every
// point: make eval's 0.9997 then, 1.0000 now; the low-texture one 0.9806 then, 0.9940 now
// (the test fails with 57967ea's sfm_template.cc). The cushions of hard sets 9403 / 9402 /
// 9401 had 0.9969 / 0.9981 / 0.9990 (README, Measured).
TEST(SfmPipeline, IngestedCushionsHaveTheirTrueSize) {
  const SceneSpec eval = ReadSceneSpec(testing::SampleData("eval/scene.json"));
  SceneObject low = BumpObject(14);
  low.name = "low";
  low.texture = testing::SampleData("textures/aero1.jpg");
  low.texture_contrast = 0.22;
  low.size_mm = {261, 229};
  low.bumps = {
      {{113.1, 122.5}, 32.7, 52.2}, {{170.9, 71.1}, 7.1, 28.2}, {{202.5, 155.4}, -11.8, 28.4}};
  low.views = ViewRingSpec();
  low.views.elevation_deg = 40;
  for (const SceneObject& object : {eval.objects[0], low}) {
    ASSERT_EQ(object.kind, "non-developable") << object.name;
    TempDir dir;
    SceneSpec spec;
    spec.file = dir / "scene.json";
    spec.seed = 9501;
    spec.objects = {object};
    std::filesystem::path folder = testing::SampleData("eval/objects") / object.name;
    if (object.name == "low") {
      WriteObjectFolder(spec, object, dir / "objects");
      folder = dir / "objects" / object.name;
    }
    const ObjectManifest m = ReadManifest(folder);
    std::filesystem::create_directories(dir / "colmap");
    const SfmTemplate t = BuildSfmTemplate(m, SfmOptions(), dir / "colmap");
    const double scale =
        MetricScaleAgainstTheRing(t, dir / "colmap" / "sparse_txt", object.views, m.extent_mm);
    std::printf("%s: metric scale of the template %.4f of the truth (camera distances)\n",
                object.name.c_str(), scale);
    EXPECT_NEAR(scale, 1.0, object.name == "low" ? 0.01 : 0.001) << object.name;
  }
}

TEST(SfmPipeline, TooFewRegisteredViewsIsAClearFailure) {
  TempDir dir;
  SceneSpec spec;
  spec.file = dir / "scene.json";
  spec.objects = {BumpObject(8)};
  WriteObjectFolder(spec, spec.objects[0], dir / "objects");
  const ObjectManifest m = ReadManifest(dir / "objects" / "bump");
  // Two views show nothing of the object: they cannot register.
  for (int i : {3, 6})
    cv::imwrite(m.ImagePath(i).string(), cv::Mat(384, 512, CV_8UC3, cv::Scalar::all(110)));
  SfmOptions o;
  o.sift.max_features = 2000;
  o.min_registered_fraction = 0.9;
  std::filesystem::create_directories(dir / "colmap");
  try {
    BuildSfmTemplate(m, o, dir / "colmap");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("objects/bump/object.json"), std::string::npos) << what;
    EXPECT_NE(what.find("of 8 views"), std::string::npos) << what;
    EXPECT_NE(what.find("8 needed"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace defrecon
