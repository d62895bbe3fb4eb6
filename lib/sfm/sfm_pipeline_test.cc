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
  // The metric scale against an independent truth: the registered cameras, mapped into the
  // template frame, lie as far apart as synth-scene placed them (a ring at distance
  // fx * extent / (0.8 min(w, h)), elevations alternating 40 and 55 degrees).
  {
    const SparseModel model = ReadSparseModelText(dir / "colmap" / "sparse_txt");
    const ViewRingSpec& ring = spec.objects[0].views;
    const double distance = ring.fx * m.extent_mm / (0.8 * std::min(ring.width, ring.height));
    std::vector<int> view;                // index in the ring
    std::vector<Eigen::Vector3d> centre;  // in mm, template axes
    for (const auto& [id, image] : model.images) {
      view.push_back(std::stoi(image.name.substr(5, 2)));
      centre.push_back(t.mm_per_model_unit * (image.Centre() - t.centroid));
    }
    const auto truth = [&](int i) -> Eigen::Vector3d {
      const double a = 2 * M_PI * i / ring.count;
      const double e = (ring.elevation_deg + (i % 2 ? 15.0 : 0.0)) * M_PI / 180;
      return Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), -std::sin(e)) *
             distance;
    };
    double ratio_sum = 0;
    int pairs = 0;
    for (size_t a = 0; a < view.size(); ++a)
      for (size_t b = a + 1; b < view.size(); ++b) {
        ratio_sum += (centre[a] - centre[b]).norm() / (truth(view[a]) - truth(view[b])).norm();
        ++pairs;
      }
    ASSERT_GT(pairs, 10);
    const double scale = ratio_sum / pairs;
    std::printf("bump: metric scale of the template %.4f of the truth (camera distances)\n", scale);
    EXPECT_NEAR(scale, 1.0, 0.02);  // was 0.93 with the covariance axes and max - min
  }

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
