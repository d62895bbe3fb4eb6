#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstring>
#include <fstream>
#include <random>

#include "objectdb/sqlite.h"
#include "option_checks.h"
#include "sfm/colmap_database.h"
#include "sfm/colmap_runner.h"
#include "sfm/object_template.h"
#include "sfm/sfm_template.h"
#include "sfm/sparse_model.h"
#include "testing.h"
#include "util/error.h"

namespace defrecon {
namespace {

using testing::TempDir;

Features RandomFeatures(int n, int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  Features f;
  f.image_width = width;
  f.image_height = height;
  f.descriptors.resize(n, kDescriptorDim);
  for (int i = 0; i < n; ++i) {
    f.keypoints.push_back({u(rng) * width, u(rng) * height, 1 + 5 * u(rng), 6 * u(rng) - 3});
    for (int k = 0; k < kDescriptorDim; ++k)
      f.descriptors(i, k) = static_cast<uint8_t>(rng() % 256);
  }
  return f;
}

TEST(ColmapDatabase, RoundTripWithColmapPixelConvention) {
  TempDir dir;
  const std::vector<ColmapCamera> cameras = {{"SIMPLE_RADIAL", 640, 480, {768, 320, 240, 0}, false},
                                             {"PINHOLE", 320, 200, {400, 410, 160, 100}, true}};
  std::vector<ColmapView> views = {{"a.png", 0, RandomFeatures(50, 640, 480, 1)},
                                   {"sub/b.png", 1, RandomFeatures(0, 320, 200, 2)},
                                   {"c.png", 0, RandomFeatures(7, 640, 480, 3)}};
  const auto path = dir / "database.db";
  WriteColmapDatabase(path, cameras, views);
  const ColmapDatabaseContents back = ReadColmapDatabase(path);
  ASSERT_EQ(back.cameras.size(), 2u);
  EXPECT_EQ(back.cameras[1].model, "PINHOLE");
  EXPECT_EQ(back.cameras[1].params, cameras[1].params);
  EXPECT_EQ(back.cameras[0].width, 640);
  ASSERT_EQ(back.views.size(), 3u);
  for (size_t i = 0; i < views.size(); ++i) {
    EXPECT_EQ(back.views[i].name, views[i].name);
    EXPECT_EQ(back.views[i].camera, views[i].camera);
    ASSERT_EQ(back.views[i].features.size(), views[i].features.size());
    EXPECT_TRUE(back.views[i].features.descriptors == views[i].features.descriptors);
    for (size_t k = 0; k < views[i].features.size(); ++k) {
      EXPECT_FLOAT_EQ(back.views[i].features.keypoints[k].x, views[i].features.keypoints[k].x);
      EXPECT_FLOAT_EQ(back.views[i].features.keypoints[k].scale,
                      views[i].features.keypoints[k].scale);
    }
  }
  EXPECT_EQ(back.verified_pairs, 0);
  // In the file itself, COLMAP's convention: the centre of the top-left pixel at 0.5, image 1
  // with camera 1, prior focal length as given.
  SqliteConnection db(path.string(), true);
  SqliteStatement k(db, "SELECT data, cols FROM keypoints WHERE image_id = 1");
  ASSERT_TRUE(k.Step());
  EXPECT_EQ(k.Int(1), 4);
  float first[4];
  std::memcpy(first, k.Blob(0).data(), sizeof(first));
  EXPECT_FLOAT_EQ(first[0], views[0].features.keypoints[0].x + 0.5f);
  EXPECT_FLOAT_EQ(first[1], views[0].features.keypoints[0].y + 0.5f);
  SqliteStatement c(db, "SELECT model, prior_focal_length FROM cameras WHERE camera_id = 2");
  ASSERT_TRUE(c.Step());
  EXPECT_EQ(c.Int(0), 1);  // PINHOLE
  EXPECT_EQ(c.Int(1), 1);
}

TEST(ColmapDatabase, RefusesBadCamerasAndExistingFiles) {
  TempDir dir;
  EXPECT_THROW(WriteColmapDatabase(dir / "a.db", {{"PINHOLE", 10, 10, {1, 2, 3}, true}}, {}),
               Error);
  EXPECT_THROW(WriteColmapDatabase(dir / "b.db", {{"FISHEYE", 10, 10, {1}, true}}, {}), Error);
  std::ofstream(dir / "c.db") << "x";
  EXPECT_THROW(WriteColmapDatabase(dir / "c.db", {}, {}), Error);
}

void WriteText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file) << text;
}

TEST(SparseModel, ReadsTextModelsAndWeightsTheErrorByObservations) {
  TempDir dir;
  WriteText(dir / "cameras.txt",
            "# comment\n1 SIMPLE_RADIAL 640 480 700 320 240 0.01\n2 PINHOLE 100 100 50 60 50 50\n");
  // A 90 degree rotation about z (qw = qz = sqrt(1/2)), t = (1, 2, 3).
  WriteText(dir / "images.txt",
            "# header\n1 0.70710678 0 0 0.70710678 1 2 3 1 a.png\n10 20 1 -1 -1 -1\n"
            "2 1 0 0 0 0 0 0 2 b.png\n\n");
  WriteText(dir / "points3D.txt",
            "1 0.5 0.25 4 10 20 30 1.0 1 0 2 5\n2 1 1 1 0 0 0 4.0 1 1 2 3 2 7 1 9\n");
  const SparseModel m = ReadSparseModelText(dir.path());
  ASSERT_EQ(m.cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(m.cameras.at(1).FocalLength(), 700);
  EXPECT_DOUBLE_EQ(m.cameras.at(2).FocalLength(), 55);
  ASSERT_EQ(m.images.size(), 2u);
  EXPECT_EQ(m.images.at(1).name, "a.png");
  const Eigen::Vector3d x = m.images.at(1).ToCamera({1, 0, 0});
  EXPECT_NEAR((x - Eigen::Vector3d(1, 3, 3)).norm(), 0, 1e-6);
  // The centre maps to the camera origin.
  EXPECT_NEAR(m.images.at(1).ToCamera(m.images.at(1).Centre()).norm(), 0, 1e-9);
  ASSERT_EQ(m.points.size(), 2u);
  EXPECT_EQ(m.points[1].track.size(), 4u);
  EXPECT_EQ(m.points[1].track[3].point2d, 9);
  EXPECT_EQ(m.NumObservations(), 6u);
  EXPECT_DOUBLE_EQ(m.MeanReprojectionError(), (2 * 1.0 + 4 * 4.0) / 6);

  WriteText(dir / "points3D.txt", "1 0.5 0.25 4 10 20 30 1.0 3 0\n");
  try {
    ReadSparseModelText(dir.path());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("points3D.txt:1"), std::string::npos) << e.what();
  }
}

TEST(PrincipalExtent, LongestSideOfARotatedBox) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 5000; ++i)
    points.push_back(r * Eigen::Vector3d(120 * u(rng), 60 * u(rng), 10 * u(rng)) +
                     Eigen::Vector3d(5, 6, 7));
  // Corners so the box is exactly known.
  for (int s = 0; s < 8; ++s)
    points.push_back(r * Eigen::Vector3d(s & 1 ? 60 : -60, s & 2 ? 30 : -30, s & 4 ? 5 : -5) +
                     Eigen::Vector3d(5, 6, 7));
  Eigen::Matrix3d axes;
  Eigen::Vector3d centroid;
  // PCA of a finite sample tilts the axes slightly, which lengthens the box a little.
  EXPECT_NEAR(PrincipalExtent(points, &axes, &centroid), 120, 0.01 * 120);
  EXPECT_NEAR(std::abs(axes.row(0).dot(r.col(0))), 1, 1e-3);
  EXPECT_NEAR(std::abs(axes.row(2).dot(r.col(2))), 1, 1e-3);
  EXPECT_NEAR(axes.determinant(), 1, 1e-9);
  EXPECT_NEAR((centroid - Eigen::Vector3d(5, 6, 7)).norm(), 0, 1.0);
}

// A few stray points, as a sparse SfM model has past the object's edges, must not turn the
// box: the smallest rectangle around every point leaned 6.0 degrees towards them here and
// measured the side 4.4% long (at 57967ea); the quantile box stays on the sides.
TEST(PrincipalExtent, StrayPointsDoNotTurnTheBox) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 6000; ++i) points.emplace_back(160 * u(rng), 120 * u(rng), 4 * u(rng));
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(95, 30), Eigen::Vector2d(-90, -35),
                                   Eigen::Vector2d(20, 75), Eigen::Vector2d(-30, -70)})
    points.emplace_back(p.x(), p.y(), 0);
  Eigen::Matrix3d axes;
  const double extent = PrincipalExtent(points, &axes, nullptr, 0.003);
  const double turn_deg = std::acos(std::min(1.0, std::abs(axes(0, 0)))) * 180 / M_PI;
  std::printf("stray points: extent %.2f mm of 160, turned %.2f degrees\n", extent, turn_deg);
  EXPECT_NEAR(extent, 160, 0.003 * 160);
  EXPECT_LT(turn_deg, 0.2);
}

TEST(AverageRootSift, MeanOfUnitVectorsRenormalised) {
  using Row = Eigen::Matrix<uint8_t, 1, kDescriptorDim>;
  Row a = Row::Zero(), b = Row::Zero();
  a[0] = 255;  // RootSIFT unit vector e0, quantised at 512 and clipped
  b[1] = 255;
  const Row mean = AverageRootSift({a, b});
  // (e0 + e1) / sqrt(2) quantised: 512 / sqrt(2) = 362 clips to 255 in both.
  EXPECT_EQ(mean[0], 255);
  EXPECT_EQ(mean[1], 255);
  Row c = Row::Zero();
  for (int i = 0; i < 16; ++i) c[i] = 128;  // norm 512: already unit
  EXPECT_TRUE(AverageRootSift({c, c, c}) == c);
  Row d = Row::Zero();
  for (int i = 0; i < 16; ++i) d[i] = 64;  // half the norm: rescaled to unit
  EXPECT_TRUE(AverageRootSift({d}) == c);
}

TEST(ColmapRunner, MissingExecutableAndFailingCommandAreClearErrors) {
  try {
    FindColmap("no-such-colmap-here", "objects/x/object.json");
    FAIL();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("objects/x/object.json"), std::string::npos) << what;
    EXPECT_NE(what.find("not found"), std::string::npos) << what;
  }
  TempDir dir;
  // /bin/sh stands in for a failing COLMAP: the error quotes the end of the log.
  try {
    RunColmap("/bin/sh", "-c", {"echo something broke here; exit 3"}, dir / "log.txt", "obj");
    FAIL();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("exit 3"), std::string::npos) << what;
    EXPECT_NE(what.find("something broke here"), std::string::npos) << what;
  }
}

TEST(SfmOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  ExpectRefused<SfmOptions>("colmap", [](SfmOptions& o) { o.colmap.clear(); });
  ExpectRefused<SfmOptions>("threads", [](SfmOptions& o) { o.threads = -1; });
  ExpectRefused<SfmOptions>("min_registered_fraction",
                            [](SfmOptions& o) { o.min_registered_fraction = 1.1; });
  ExpectRefused<SfmOptions>("min_points", [](SfmOptions& o) { o.min_points = -1; });
  ExpectRefused<SfmOptions>("max_point_error_px", [](SfmOptions& o) { o.max_point_error_px = 0; });
  ExpectRefused<SfmOptions>("extent_trim", [](SfmOptions& o) { o.extent_trim = 0.5; });
  ExpectRefused<SfmOptions>("extent_size_quantile",
                            [](SfmOptions& o) { o.extent_size_quantile = 0.2; });
  ExpectRefused<TemplateOptions>("edge_threshold",
                                 [](TemplateOptions& o) { o.sift.edge_threshold = 0; });
  ExpectRefused<TemplateOptions>("min_features",
                                 [](TemplateOptions& o) { o.sheet.min_features = -1; });
  ExpectRefused<TemplateOptions>("extent_trim", [](TemplateOptions& o) { o.sfm.extent_trim = -1; });
}

// The recipe changes with what the kind's template depends on, and only with that.
TEST(TemplateRecipe, NamesTheOptionsOfTheObjectsKind) {
  ObjectRecord sheet, surface;
  surface.kind = ObjectKind::kNonDevelopable;
  sheet.sources = surface.sources = {{"object.json", "ab"}};
  const TemplateOptions o;
  TemplateOptions sfm = o, resolution = o, sources = o;
  sfm.sfm.min_points = 7;
  resolution.sheet.px_per_mm = 3;
  EXPECT_EQ(TemplateRecipe(sheet, sfm), TemplateRecipe(sheet, o));
  EXPECT_NE(TemplateRecipe(surface, sfm), TemplateRecipe(surface, o));
  EXPECT_NE(TemplateRecipe(sheet, resolution), TemplateRecipe(sheet, o));
  ObjectRecord changed = sheet;
  changed.sources[0].sha256 = "cd";
  EXPECT_NE(TemplateRecipe(changed, o), TemplateRecipe(sheet, o));
}

}  // namespace
}  // namespace defrecon
