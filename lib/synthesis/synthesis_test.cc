#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "option_checks.h"
#include "results/ground_truth.h"
#include "synthesis/random_scene.h"
#include "synthesis/renderer.h"
#include "synthesis/scene.h"
#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

using testing::SampleData;
using testing::TempDir;

cv::Mat Texture() {
  const cv::Mat t = cv::imread(SampleData("textures/fruits.jpg").string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(t.empty());
  return t;
}

// The homography texture pixels -> image pixels of a planar sheet, from its four corners
// projected independently of the renderer.
cv::Mat CornerHomography(const Camera& camera, const RigidPose& pose, const Eigen::Vector2d& size,
                         const cv::Mat& texture) {
  std::vector<cv::Point2f> src, dst;
  for (const Eigen::Vector2d& c :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(size.x(), 0), Eigen::Vector2d(size.x(), size.y()),
        Eigen::Vector2d(0, size.y())}) {
    // Texture pixel centres at integers: the sheet corners are at -0.5 and cols - 0.5.
    src.emplace_back(c.x() / size.x() * texture.cols - 0.5, c.y() / size.y() * texture.rows - 0.5);
    const Eigen::Vector2d p =
        Project(camera, pose.Apply({c.x() - size.x() / 2, c.y() - size.y() / 2, 0}));
    dst.emplace_back(p.x(), p.y());
  }
  return cv::getPerspectiveTransform(src, dst);
}

struct Difference {
  double mean = 0, rms = 0;
  int pixels = 0;
};

// Photo minus reference over the pixels well inside the sheet (id mask eroded).
Difference Compare(const cv::Mat& photo, const cv::Mat& reference, const cv::Mat& id_mask) {
  cv::Mat inside;
  cv::erode(id_mask > 0, inside, cv::Mat(), cv::Point(-1, -1), 3);
  Difference d;
  double sum = 0, sum2 = 0;
  for (int y = 0; y < photo.rows; ++y)
    for (int x = 0; x < photo.cols; ++x) {
      if (!inside.at<uint8_t>(y, x)) continue;
      for (int c = 0; c < 3; ++c) {
        const double e = photo.at<cv::Vec3b>(y, x)[c] - reference.at<cv::Vec3b>(y, x)[c];
        sum += e, sum2 += e * e;
        ++d.pixels;
      }
    }
  d.mean = sum / d.pixels;
  d.rms = std::sqrt(sum2 / d.pixels);
  return d;
}

// Must show: a flat sheet photographed fronto-parallel equals the texture warped by the known
// homography, up to the added noise; a tilted one too (perspective-correct interpolation).
TEST(Renderer, FlatSheetMatchesTheHomographyWarpWithinTheNoise) {
  const cv::Mat texture = Texture();
  const Camera camera = DefaultCamera(480, 360);
  const Eigen::Vector2d size(300, 240);
  const SurfaceModel flat = SurfaceModel::Flat(size);
  const double sigma = 3.0;
  for (const Eigen::Vector3d& rotation : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(25, -30, 10)}) {
    RigidPose pose;
    pose.R = RotationFromEulerDeg(rotation);
    pose.t = {8, -5, 650};
    RenderItem item{&flat, pose, ToFloatBgr(texture), {}, 1};
    RenderOptions options;
    options.supersampling = 1;  // one sample at the pixel centre, as warpPerspective takes
    const cv::Mat background(camera.height, camera.width, CV_32FC3, cv::Scalar::all(0));
    const Rendering r = Render(camera, {item}, background, options);
    cv::Mat reference;
    cv::warpPerspective(texture, reference, CornerHomography(camera, pose, size, texture),
                        camera.width > 0 ? cv::Size(camera.width, camera.height) : cv::Size(),
                        cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    const Difference clean = Compare(ApplySensor(r.image, 1, 0, 0, 1), reference, r.id_mask);
    const Difference noisy = Compare(ApplySensor(r.image, 1, 0, sigma, 1), reference, r.id_mask);
    ASSERT_GT(clean.pixels, 100000);
    std::printf(
        "rotation %s: photo - warped texture over %d values: noise-free rms %.3f, "
        "with sigma %.1f noise mean %.3f rms %.3f\n",
        rotation.isZero() ? "fronto" : "tilted", clean.pixels, clean.rms, sigma, noisy.mean,
        noisy.rms);
    // Without noise only rounding and OpenCV's fixed-point interpolation remain.
    EXPECT_LT(clean.rms, 1.0) << rotation.transpose();
    EXPECT_NEAR(noisy.mean, 0, 0.1);
    EXPECT_NEAR(noisy.rms, std::hypot(sigma, clean.rms), 0.1 * sigma);
    // A one-pixel shift of the reference is far outside the noise: the test can fail.
    cv::Mat shifted;
    cv::warpAffine(reference, shifted, cv::Mat(cv::Matx23d(1, 0, 1, 0, 1, 0)), reference.size());
    EXPECT_GT(Compare(ApplySensor(r.image, 1, 0, 0, 1), shifted, r.id_mask).rms, 3 * clean.rms);
  }
}

TEST(Renderer, SupersamplingIsABoxFilterOfTheSameImage) {
  // The supersampled rendering of a fronto sheet equals the single-sample rendering of the
  // same scene at S times the resolution, averaged over S x S blocks.
  const cv::Mat texture = ToFloatBgr(Texture());
  const SurfaceModel flat = SurfaceModel::Flat({300, 240});
  RigidPose pose;
  pose.R = RotationFromEulerDeg({10, 15, 0});
  pose.t = {0, 0, 1300};
  const int S = 3;
  Camera small = DefaultCamera(200, 150);
  Camera big = small;
  big.width *= S, big.height *= S;
  big.K.row(0) *= S, big.K.row(1) *= S;
  big.K(0, 2) = S * (small.cx() + 0.5) - 0.5;  // the same continuous image plane
  big.K(1, 2) = S * (small.cy() + 0.5) - 0.5;
  RenderOptions o;
  o.supersampling = S;
  const Rendering a = Render(small, {{&flat, pose, texture, {}, 1}},
                             cv::Mat(150, 200, CV_32FC3, cv::Scalar::all(50)), o);
  o.supersampling = 1;
  const Rendering b = Render(big, {{&flat, pose, texture, {}, 1}},
                             cv::Mat(450, 600, CV_32FC3, cv::Scalar::all(50)), o);
  cv::Mat averaged;
  cv::resize(b.image, averaged, a.image.size(), 0, 0, cv::INTER_AREA);
  double worst = 0;
  for (int y = 0; y < a.image.rows; ++y)
    for (int x = 0; x < a.image.cols; ++x)
      worst = std::max(worst, cv::norm(a.image.at<cv::Vec3f>(y, x) - averaged.at<cv::Vec3f>(y, x),
                                       cv::NORM_INF));
  EXPECT_LT(worst, 0.05);
}

// Must show: the true 3D points of visible template points project onto that object's pixels.
TEST(Renderer, VisibleTruePointsLandOnTheirObjectInTheIdMask) {
  const cv::Mat texture = ToFloatBgr(Texture());
  const Camera camera = DefaultCamera(640, 480);
  const SurfaceModel sheet = SurfaceModel::Cylinder({300, 220}, 25, {0.006, 0.004});
  const SurfaceModel curl = SurfaceModel::Cylinder({200, 150}, 100, {-0.012});
  const SurfaceModel field = SurfaceModel::Heightfield({180, 140}, {{{90, 70}, 35, 40}});
  std::vector<RenderItem> items(3);
  items[0] = {&sheet, {RotationFromEulerDeg({-15, 20, 5}), {0, 0, 1200}}, texture, {}, 1};
  items[1] = {&curl, {RotationFromEulerDeg({10, -50, 0}), {120, 40, 1000}}, texture, {}, 2};
  items[2] = {&field, {RotationFromEulerDeg({30, 0, 40}), {-150, -60, 950}}, texture, {}, 3};
  RenderOptions o;
  o.supersampling = 3;
  const Rendering r = Render(camera, items, cv::Mat(480, 640, CV_32FC3, cv::Scalar::all(0)), o);
  std::mt19937 rng(3);
  for (size_t k = 0; k < items.size(); ++k) {
    GtObject g;
    g.surface = *items[k].surface;
    g.pose = items[k].pose;
    g.visibility = r.visibility[k];
    g.visibility_mm_per_px = r.visibility_mm_per_px[k];
    GroundTruth gt;
    gt.camera = camera;
    std::uniform_real_distribution<double> u(0, g.surface.size_mm().x()),
        v(0, g.surface.size_mm().y());
    // Away from boundaries (a uniform 5 x 5 neighbourhood) the mask must agree exactly; at
    // boundaries a pixel holds its majority, so only most points agree there.
    auto uniform_id = [&](int x, int y) -> int {
      const int id = r.id_mask.at<uint8_t>(y, x);
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx)
          if (r.id_mask.at<uint8_t>(y + dy, x + dx) != id) return -1;
      return id;
    };
    int visible = 0, exact = 0, near = 0, hidden = 0, hidden_elsewhere = 0;
    int interior_visible = 0, interior_hidden = 0;
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector2d uv(u(rng), v(rng));
      const Eigen::Vector3d X = TrueSurfacePoint(g, uv);
      const Eigen::Vector2d p = Project(camera, X);
      const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
      if (x < 2 || y < 2 || x >= camera.width - 2 || y >= camera.height - 2) continue;
      const int id = r.id_mask.at<uint8_t>(y, x), uniform = uniform_id(x, y);
      if (TrueImagePoint(gt, g, uv)) {
        ++visible;
        exact += id == items[k].id;
        bool any = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            any = any || r.id_mask.at<uint8_t>(y + dy, x + dx) == items[k].id;
        near += any;
        if (uniform >= 0) {
          ++interior_visible;
          EXPECT_EQ(uniform, items[k].id) << k << " uv " << uv.transpose();
        }
      } else if ((g.pose.R * g.surface.Normal(uv)).dot(X) < 0) {  // facing us, yet hidden
        ++hidden;
        hidden_elsewhere += id != items[k].id;
        if (uniform >= 0) {
          ++interior_hidden;
          EXPECT_NE(uniform, items[k].id) << k << " uv " << uv.transpose();
        }
      }
    }
    std::printf(
        "object %zu: %d visible points, %.2f%% on its id, %.2f%% within one pixel, "
        "%d away from boundaries all on it; %d hidden, %.2f%% on another id\n",
        k, visible, 100.0 * exact / visible, 100.0 * near / visible, interior_visible, hidden,
        hidden ? 100.0 * hidden_elsewhere / hidden : 0.0);
    ASSERT_GT(interior_visible, 1000) << k;
    EXPECT_GE(exact, 0.98 * visible) << k;
    EXPECT_GE(near, 0.999 * visible) << k;
    if (hidden > 100) {
      EXPECT_GE(hidden_elsewhere, 0.95 * hidden) << k;
      EXPECT_GT(interior_hidden, 0) << k;
    }
  }
  // The scene has occlusions: the front objects hide part of the sheet.
  EXPECT_LT(r.visible_fraction[0], 0.97);
  EXPECT_GT(r.visible_fraction[0], 0.3);
}

TEST(Renderer, BackSideIsPlain) {
  // A sheet turned away from the camera shows its plain back colour, not the texture.
  const SurfaceModel flat = SurfaceModel::Flat({200, 200});
  const Camera camera = DefaultCamera(160, 120);
  RenderItem item{&flat,
                  {RotationFromEulerDeg({0, 180, 0}), {0, 0, 800}},
                  ToFloatBgr(Texture()),
                  cv::Vec3f(10, 200, 30),
                  1};
  const Rendering r = Render(camera, {item}, cv::Mat(120, 160, CV_32FC3, cv::Scalar::all(0)), {});
  EXPECT_LT(cv::norm(r.image.at<cv::Vec3f>(60, 80) - cv::Vec3f(10, 200, 30)), 1e-3);
  EXPECT_EQ(cv::countNonZero(r.visibility[0]), 0);
}

SceneSpec WriteSpec(const fs::path& dir, const std::string& body) {
  const fs::path file = dir / "scene.json";
  WriteFileAtomic(file, body);
  return ReadSceneSpec(file);
}

std::string Textures(const std::string& name) {
  return "\"" + SampleData("textures/" + name).string() + "\"";
}

TEST(Scene, ObjectFoldersPassTheManifestValidation) {
  TempDir tmp;
  const SceneSpec spec = WriteSpec(tmp.path(),
                                   R"({"objects": [
        {"name": "cushion", "kind": "non-developable", "texture": )" +
                                       Textures("baboon.jpg") + R"(,
         "size_mm": [240, 180], "bumps": [{"center_mm": [120, 90], "height_mm": 30, "sigma_mm": 50}],
         "views": {"count": 12, "width": 256, "height": 192, "fx": 230}},
        {"name": "flat", "kind": "developable", "texture": )" +
                                       Textures("fruits.jpg") + R"(,
         "size_mm": [200, 150], "sheet_photo": {"width": 400}},
        {"name": "angled", "kind": "developable", "texture": )" +
                                       Textures("fruits.jpg") + R"(,
         "size_mm": [200, 150], "sheet_photo": {"angled": true, "width": 480, "height": 360,
         "background": )" + Textures("stuff.jpg") +
                                       R"(}}]})");
  for (const SceneObject& o : spec.objects) WriteObjectFolder(spec, o, tmp / "objects");
  const ObjectManifest cushion = ReadManifest(tmp / "objects" / "cushion");
  EXPECT_EQ(cushion.kind, ObjectKind::kNonDevelopable);
  EXPECT_EQ(cushion.images.size(), 12u);
  ASSERT_TRUE(cushion.camera.has_value());
  EXPECT_EQ(cushion.camera->params[0], 230);
  // The extent is the footprint's long side for this gentle bump (PCA box, independent check).
  EXPECT_NEAR(cushion.extent_mm, 240, 2);

  const ObjectManifest flat = ReadManifest(tmp / "objects" / "flat");
  EXPECT_FALSE(flat.corners_px.has_value());
  const cv::Mat photo = cv::imread(flat.ImagePath(0).string());
  EXPECT_EQ(photo.cols, 400);
  EXPECT_EQ(photo.rows, 300);

  // The angled photo rectified through its corners_px gives back the texture.
  const ObjectManifest angled = ReadManifest(tmp / "objects" / "angled");
  ASSERT_TRUE(angled.corners_px.has_value());
  const cv::Mat angled_photo = cv::imread(angled.ImagePath(0).string());
  const cv::Mat texture = Texture();
  const double px_per_mm = 1.5;
  const Eigen::Matrix3d H = SheetHomography(*angled.corners_px, angled.size_mm, px_per_mm);
  cv::Mat Hcv(3, 3, CV_64F), rectified, expected;
  for (int i = 0; i < 9; ++i) Hcv.at<double>(i / 3, i % 3) = H(i / 3, i % 3);
  cv::warpPerspective(angled_photo, rectified, Hcv, cv::Size(300, 225));
  cv::resize(texture, expected, cv::Size(300, 225), 0, 0, cv::INTER_AREA);
  cv::Mat diff;
  cv::absdiff(rectified(cv::Rect(10, 10, 280, 205)), expected(cv::Rect(10, 10, 280, 205)), diff);
  const double registered = cv::mean(diff)[0];
  EXPECT_LT(registered, 12);  // resampling blur and JPEG, not misregistration
  cv::Mat shifted;
  cv::warpAffine(expected, shifted, cv::Mat(cv::Matx23d(1, 0, 2, 0, 1, 0)), expected.size());
  cv::absdiff(rectified(cv::Rect(10, 10, 280, 205)), shifted(cv::Rect(10, 10, 280, 205)), diff);
  EXPECT_GT(cv::mean(diff)[0], 1.5 * registered);
}

TEST(Scene, PhotosWithGroundTruthAreDeterministic) {
  TempDir tmp;
  const std::string body =
      R"({"seed": 5, "objects": [
        {"name": "poster", "kind": "developable", "texture": )" +
      Textures("starry_night.jpg") + R"(, "size_mm": [300, 220]},
        {"name": "leaflet", "kind": "developable", "in_database": false, "texture": )" +
      Textures("messi5.jpg") + R"(, "size_mm": [150, 100]}],
       "photos": [{"stem": "a", "width": 320, "height": 240, "fx": 400, "background": )" +
      Textures("home.jpg") + R"(,
         "instances": [{"object": "poster", "center_px": [160, 120], "depth_mm": 700, "rotation_deg": [10, 20, 0],
                        "bend": {"direction_deg": 10, "curvature_per_mm": [0.005, 0.002]}},
                       {"object": "leaflet", "center_px": [80, 60], "depth_mm": 600}]},
        {"stem": "empty", "width": 320, "height": 240, "fx": 400}]})";
  const SceneSpec spec = WriteSpec(tmp.path(), body);
  std::string first;
  for (int run = 0; run < 2; ++run) {
    for (size_t i = 0; i < spec.photos.size(); ++i)
      WritePhoto(spec, i, tmp / ("images" + std::to_string(run)),
                 tmp / ("gt" + std::to_string(run)));
    const std::string bytes = testing::FileBytes(tmp / ("images" + std::to_string(run)) / "a.jpg");
    if (run == 0) {
      first = bytes;
    } else {
      EXPECT_EQ(bytes, first);
    }
  }
  const GroundTruth gt = ReadGroundTruth(tmp / "gt0" / "a");
  ASSERT_EQ(gt.objects.size(), 2u);
  EXPECT_TRUE(gt.objects[0].in_database);
  EXPECT_FALSE(gt.objects[1].in_database);
  // The template centre projects where the spec put it.
  const Eigen::Vector2d c = Project(gt.camera, TrueSurfacePoint(gt.objects[0], {150, 110}));
  EXPECT_NEAR(c.x(), 160, 1e-6);
  EXPECT_NEAR(c.y(), 120, 1e-6);
  EXPECT_TRUE(ReadGroundTruth(tmp / "gt0" / "empty").objects.empty());
  EXPECT_EQ(cv::countNonZero(ReadGroundTruth(tmp / "gt0" / "empty").id_mask), 0);
}

TEST(Scene, BadSpecsNameTheField) {
  TempDir tmp;
  auto error_of = [&](const std::string& body) -> std::string {
    try {
      WriteSpec(tmp.path(), body);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(
      error_of(
          R"({"objects": [{"name": "A", "kind": "developable", "texture": "t.jpg", "size_mm": [1, 1]}]})")
          .find("objects[0].name"),
      std::string::npos);
  EXPECT_NE(
      error_of(
          R"({"objects": [], "photos": [{"stem": "a", "instances": [{"object": "x", "center_px": [1, 1], "depth_mm": 5}]}]})")
          .find("photos[0].instances[0].object"),
      std::string::npos);
  EXPECT_NE(
      error_of(R"({"objects": [], "photos": [{"stem": "a", "jpeg": 3}]})").find("photos[0].jpeg"),
      std::string::npos);
  // A deformed heightfield is for non-developable objects only, and checked like the object's.
  const std::string sheet =
      R"({"objects": [{"name": "s", "kind": "developable", "texture": "t.jpg", "size_mm": [1, 1]}],)";
  EXPECT_NE(error_of(sheet + R"("photos": [{"stem": "a", "instances": [{"object": "s",
      "center_px": [1, 1], "depth_mm": 5, "bumps": [{"center_mm": [0, 0], "height_mm": 1,
      "sigma_mm": 1}]}]}]})")
                .find("photos[0].instances[0].bumps"),
            std::string::npos);
  const std::string cushion =
      R"({"objects": [{"name": "c", "kind": "non-developable", "texture": "t.jpg", "size_mm": [1, 1],
      "bumps": [{"center_mm": [0, 0], "height_mm": 1, "sigma_mm": 1}]}],)";
  EXPECT_NE(error_of(cushion + R"("photos": [{"stem": "a", "instances": [{"object": "c",
      "center_px": [1, 1], "depth_mm": 5, "bumps": [{"center_mm": [0, 0], "height_mm": 1,
      "sigma_mm": -2}]}]}]})")
                .find("photos[0].instances[0].bumps[0].sigma_mm"),
            std::string::npos);
}

// Metric tensor J^T J of the map (u, v) -> 3D by central differences.
Eigen::Matrix2d Metric(const SurfaceModel& s, const Eigen::Vector2d& uv) {
  const double h = 1e-4;
  Eigen::Matrix<double, 3, 2> J;
  J.col(0) = (s.Point(uv + Eigen::Vector2d(h, 0)) - s.Point(uv - Eigen::Vector2d(h, 0))) / (2 * h);
  J.col(1) = (s.Point(uv + Eigen::Vector2d(0, h)) - s.Point(uv - Eigen::Vector2d(0, h))) / (2 * h);
  return J.transpose() * J;
}

// Must show: a stretched sheet's corners project where R diag(sx, sy) R^T of the template
// corner does, the photo covers the stretched sheet (not the template), and the ground truth
// carries the stretch.
TEST(Scene, AStretchedFlatSheetProjectsItsCornersAnalytically) {
  TempDir tmp;
  const SceneSpec spec = WriteSpec(tmp.path(), R"({"objects": [
        {"name": "rubber", "kind": "developable", "deformation": "extensible", "stiffness": 20,
         "texture": )" + Textures("fruits.jpg") + R"(, "size_mm": [200, 150]}],
       "photos": [{"stem": "a", "width": 320, "height": 240, "fx": 400,
         "instances": [{"object": "rubber", "center_px": [160, 120], "depth_mm": 900,
                        "rotation_deg": [10, -15, 5],
                        "stretch": {"scale": [1.3, 1.05], "direction_deg": 30}}]}]})");
  const GroundTruth gt = WritePhoto(spec, 0, tmp / "images", tmp / "gt");
  const GroundTruth back = ReadGroundTruth(tmp / "gt" / "a");
  ASSERT_EQ(back.objects.size(), 1u);
  const PlaneMap& map = back.objects[0].surface.plane_map();
  EXPECT_EQ(map.type, PlaneMap::Type::kStretch);
  EXPECT_EQ(map.scale, Eigen::Vector2d(1.3, 1.05));
  EXPECT_EQ(map.direction_deg, 30);

  const double a = 30 * 3.14159265358979323846 / 180;
  const Eigen::Vector2d d(std::cos(a), std::sin(a)), e(-std::sin(a), std::cos(a));
  const Eigen::Matrix3d R = RotationFromEulerDeg({10, -15, 5});
  const Eigen::Vector3d t(0, 0, 900);  // the centre projects to the principal point
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(200, 0),
                                   Eigen::Vector2d(200, 150), Eigen::Vector2d(0, 150)}) {
    const Eigen::Vector2d p = c - Eigen::Vector2d(100, 75);
    const Eigen::Vector2d q = 1.3 * p.dot(d) * d + 1.05 * p.dot(e) * e;
    const Eigen::Vector3d X = R * Eigen::Vector3d(q.x(), q.y(), 0) + t;
    const Eigen::Vector2d expected(400 * X.x() / X.z() + 160, 400 * X.y() / X.z() + 120);
    EXPECT_LT((Project(back.camera, TrueSurfacePoint(back.objects[0], c)) - expected).norm(), 1e-9);
    // Just inside the stretched corner, outside the template's own outline: drawn.
    const Eigen::Vector2d inner =
        Project(back.camera, R * Eigen::Vector3d(0.97 * q.x(), 0.97 * q.y(), 0) + t);
    EXPECT_EQ(gt.id_mask.at<uint8_t>(static_cast<int>(std::lround(inner.y())),
                                     static_cast<int>(std::lround(inner.x()))),
              1);
  }
  // The flat stretched sheet has the metric A^T A = A^2 everywhere.
  const Eigen::Matrix2d A = 1.3 * d * d.transpose() + 1.05 * e * e.transpose();
  EXPECT_TRUE(Metric(back.objects[0].surface, {40, 120}).isApprox(A * A, 1e-6));
  // The deformation model goes into the manifest.
  WriteObjectFolder(spec, spec.objects[0], tmp / "objects");
  const Json manifest = ReadJsonFile(tmp / "objects" / "rubber" / "object.json");
  EXPECT_EQ(manifest["deformation"], "extensible");
  EXPECT_EQ(manifest["stiffness"], 20);
}

// Must show: a conformal sheet keeps angles (its metric is lambda^2 I, also bent), its local
// scale lambda stays within [1 - c, 1 + c] and reaches both ends at the corners along a.
TEST(Scene, AConformalSheetKeepsAnglesWithinItsScaleRange) {
  SceneObject balloon;
  balloon.size_mm = {240, 160};
  SceneInstance flat, bent;
  flat.conformal_scale_change = bent.conformal_scale_change = 0.05;
  bent.bend_direction_deg = 20;
  bent.curvature_per_mm = {0.004, 0.002};
  const SurfaceModel f = InstanceSurface(balloon, flat), b = InstanceSurface(balloon, bent);
  EXPECT_EQ(f.plane_map().type, PlaneMap::Type::kConformal);
  double lo = 10, hi = 0;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 240), v(0, 160);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d uv(u(rng), v(rng));
    for (const SurfaceModel* s : {&f, &b}) {
      const Eigen::Matrix2d m = Metric(*s, uv);
      const double lambda2 = 0.5 * m.trace();
      EXPECT_NEAR(m(0, 1), 0, 1e-6 * lambda2);
      EXPECT_NEAR(m(0, 0), m(1, 1), 1e-6 * lambda2);
      lo = std::min(lo, std::sqrt(lambda2)), hi = std::max(hi, std::sqrt(lambda2));
    }
    // The analytic Jacobian is the scaled rotation whose scale |1 + 2 k z| the metric shows.
    const Eigen::Matrix2d J = f.plane_map().Jacobian(uv - Eigen::Vector2d(120, 80));
    EXPECT_NEAR(J(0, 0), J(1, 1), 1e-15);
    EXPECT_NEAR(J(0, 1), -J(1, 0), 1e-15);
    EXPECT_NEAR(J.col(0).squaredNorm(), 0.5 * Metric(f, uv).trace(), 1e-6);
  }
  EXPECT_GE(lo, 0.95 - 1e-9);
  EXPECT_LE(hi, 1.05 + 1e-9);
  EXPECT_GT(hi - lo, 0.06);  // random points come near the corners' 0.95 .. 1.05
  EXPECT_NEAR(std::sqrt(0.5 * Metric(f, {240, 160}).trace()), 1.05, 1e-6);
  EXPECT_NEAR(std::sqrt(0.5 * Metric(f, {0, 0}).trace()), 0.95, 1e-6);
}

TEST(Scene, PlaneMapsAreRefusedOutOfRangeAndOnHeightfields) {
  TempDir tmp;
  const std::string sheet =
      R"({"objects": [{"name": "s", "kind": "developable", "texture": "t.jpg", "size_mm": [1, 1]},
      {"name": "c", "kind": "non-developable", "texture": "t.jpg", "size_mm": [1, 1],
       "bumps": [{"center_mm": [0, 0], "height_mm": 1, "sigma_mm": 1}]}],
      "photos": [{"stem": "a", "instances": [)";
  const auto spec = [&](const std::string& instance) {
    return [&, instance] { WriteSpec(tmp.path(), sheet + instance + "]}]}"); };
  };
  testing::ExpectError(spec(R"({"object": "s", "center_px": [1, 1], "depth_mm": 5,
      "stretch": {"scale": [2.5, 1]}})"),
                       "photos[0].instances[0].stretch.scale: expected factors in [0.5, 2]");
  testing::ExpectError(spec(R"({"object": "s", "center_px": [1, 1], "depth_mm": 5,
      "conformal": {"scale_change": 0.7}})"),
                       "photos[0].instances[0].conformal.scale_change");
  testing::ExpectError(spec(R"({"object": "s", "center_px": [1, 1], "depth_mm": 5,
      "stretch": {"scale": [1, 1]}, "conformal": {"scale_change": 0.1}})"),
                       "photos[0].instances[0].conformal: give either");
  testing::ExpectError(spec(R"({"object": "c", "center_px": [1, 1], "depth_mm": 5,
      "stretch": {"scale": [1.1, 1]}})"),
                       "photos[0].instances[0].stretch: only a developable");
  testing::ExpectError(
      [&] {
        WriteSpec(tmp.path(), R"({"objects": [{"name": "s", "kind": "developable",
          "deformation": "elastic", "texture": "t.jpg", "size_mm": [1, 1]}]})");
      },
      "objects[0].deformation");
}

TEST(Scene, AnInstanceHeightfieldReplacesTheObjects) {
  SceneObject cushion;
  cushion.kind = "non-developable";
  cushion.size_mm = {100, 80};
  cushion.bumps = {{Eigen::Vector2d(50, 40), 20, 15}};
  SceneInstance as_built, squashed;
  squashed.bumps = {{Eigen::Vector2d(50, 40), 12, 18}};
  EXPECT_DOUBLE_EQ(InstanceSurface(cushion, as_built).Height({50, 40}), 20);
  EXPECT_DOUBLE_EQ(InstanceSurface(cushion, squashed).Height({50, 40}), 12);
}

}  // namespace
}  // namespace defrecon

namespace defrecon {
namespace {

// Four sample textures, the last a distractor.
RandomSceneOptions FourTextures(uint64_t seed, int photos) {
  RandomSceneOptions o;
  o.seed = seed;
  o.photos = photos;
  for (const char* t : {"starry_night.jpg", "fruits.jpg", "building.jpg", "messi5.jpg"})
    o.textures.push_back(testing::SampleData(std::string("textures/") + t).string());
  o.distractors = 1;
  return o;
}

TEST(RandomScene, IsAValidSpecFixedByTheSeed) {
  testing::TempDir tmp;
  RandomSceneOptions o = FourTextures(11, 30);
  o.backgrounds = {testing::SampleData("textures/home.jpg").string()};
  const Json a = RandomSceneSpec(o);
  EXPECT_EQ(a, RandomSceneSpec(o));
  o.seed = 12;
  EXPECT_NE(a, RandomSceneSpec(o));
  WriteJsonFile(tmp / "random.json", a);
  const SceneSpec spec = ReadSceneSpec(tmp / "random.json");
  ASSERT_EQ(spec.photos.size(), 30u);
  EXPECT_FALSE(spec.objects.back().in_database);
  std::vector<int> counts(5, 0);
  for (const ScenePhoto& p : spec.photos) {
    int in_db = 0;
    for (const SceneInstance& s : p.instances) {
      in_db += spec.Find(s.object)->in_database;
      EXPECT_GE(s.center_px.x(), 0);
      EXPECT_LE(s.center_px.x(), p.width);
    }
    ASSERT_LE(in_db, 3);
    ++counts[in_db];
  }
  for (int k = 0; k <= 3; ++k) EXPECT_GT(counts[k], 0) << k;  // empty to three-object photos
}

TEST(RandomScene, LowTextureObjectsAreDrawnApartFromTheRest) {
  RandomSceneOptions o;
  o.seed = 21;
  o.photos = 5;
  for (const char* t : {"starry_night.jpg", "fruits.jpg", "building.jpg", "messi5.jpg"})
    o.textures.push_back(t);
  const Json plain = RandomSceneSpec(o);
  o.low_texture_share = 1;
  Json low = RandomSceneSpec(o);
  for (Json& object : low["objects"]) {
    const double c = object.at("texture_contrast").get<double>();
    EXPECT_GE(c, 0.15);
    EXPECT_LE(c, 0.35);
    object.erase("texture_contrast");
  }
  EXPECT_EQ(low, plain);  // a seed's scene is otherwise what it was without them
}

TEST(RandomScene, CushionsReplaceTheLastSheetsAndChangeShapeInEachPhoto) {
  testing::TempDir tmp;
  RandomSceneOptions o = FourTextures(31, 20);
  const Json sheets = RandomSceneSpec(o);
  o.non_developable = 2;
  o.max_height_change = 0.2;
  const Json cushions = RandomSceneSpec(o);
  WriteJsonFile(tmp / "random.json", cushions);
  const SceneSpec spec = ReadSceneSpec(tmp / "random.json");  // a valid spec
  ASSERT_EQ(spec.objects.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    const bool cushion = i == 1 || i == 2;
    EXPECT_EQ(spec.objects[i].kind, cushion ? "non-developable" : "developable") << i;
    EXPECT_EQ(spec.objects[i].deformation, cushion ? "relief" : "") << i;
  }
  EXPECT_EQ(spec.objects[1].bumps.size(), 3u);
  EXPECT_EQ(cushions["objects"][0], sheets["objects"][0]);
  EXPECT_EQ(cushions["objects"][3], sheets["objects"][3]);  // the distractor
  int seen = 0;
  for (size_t p = 0; p < spec.photos.size(); ++p) {
    const ScenePhoto& photo = spec.photos[p];
    ASSERT_EQ(photo.instances.size(), sheets["photos"][p]["instances"].size());
    for (size_t k = 0; k < photo.instances.size(); ++k) {
      const SceneInstance& s = photo.instances[k];
      const Json& was = sheets["photos"][p]["instances"][k];
      // The same place and pose in the photo as the sheet it replaces.
      EXPECT_EQ(s.center_px.x(), was["center_px"][0].get<double>());
      EXPECT_EQ(s.rotation_deg.x(), was["rotation_deg"][0].get<double>());
      const SceneObject& object = *spec.Find(s.object);
      if (object.kind == "developable") {
        EXPECT_TRUE(s.bumps.empty());
        continue;
      }
      ++seen;
      EXPECT_TRUE(s.curvature_per_mm.empty());
      ASSERT_EQ(s.bumps.size(), object.bumps.size());
      double changed = 0;
      for (size_t b = 0; b < s.bumps.size(); ++b) {
        const double ratio = s.bumps[b].height_mm / object.bumps[b].height_mm;
        EXPECT_GE(ratio, 0.8 - 0.01);
        EXPECT_LE(ratio, 1.2 + 0.01);
        EXPECT_LE((s.bumps[b].center_mm - object.bumps[b].center_mm).lpNorm<Eigen::Infinity>(),
                  0.2 * 0.2 * object.size_mm.x() + 0.1);
        changed += std::abs(ratio - 1);
      }
      EXPECT_GT(changed, 0.01);  // deformed, not the rest shape
    }
  }
  EXPECT_GT(seen, 5);
  o.non_developable = 4;  // more than the database's textures
  EXPECT_THROW(RandomSceneSpec(o), Error);
}

TEST(Scene, ALowTextureObjectHasItsContrastScaled) {
  TempDir tmp;
  const auto spec = [&](const std::string& contrast) {
    return WriteSpec(tmp.path(), R"({"objects": [{"name": "sheet", "kind": "developable",
        "texture": )" + Textures("fruits.jpg") +
                                     R"(, "size_mm": [200, 150],
        "sheet_photo": {"width": 400})" +
                                     contrast + "}]}");
  };
  // Grey-level spread of the object's database photo.
  const auto spread = [&](const SceneSpec& s) {
    WriteObjectFolder(s, s.objects[0], tmp / "objects");
    cv::Mat grey = cv::imread(ReadManifest(tmp / "objects" / "sheet").ImagePath(0).string(),
                              cv::IMREAD_GRAYSCALE);
    cv::Scalar mean, sigma;
    cv::meanStdDev(grey, mean, sigma);
    return sigma[0];
  };
  const double full = spread(spec("")), low = spread(spec(R"(, "texture_contrast": 0.25)"));
  std::printf("grey-level spread: %.1f at full contrast, %.1f at 0.25\n", full, low);
  EXPECT_NEAR(low / full, 0.25, 0.03);  // (the photo's noise adds a little)
  testing::ExpectError([&] { spec(R"(, "texture_contrast": 0)"); }, "objects[0].texture_contrast");
  testing::ExpectError([&] { spec(R"(, "texture_contrast": 1.5)"); },
                       "expected 0 < texture_contrast <= 1");
}

TEST(RenderOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  using O = RenderOptions;
  ExpectRefused<O>("supersampling", [](O& o) { o.supersampling = 0; });
  ExpectRefused<O>("ambient", [](O& o) { o.ambient = 1.5; });
  ExpectRefused<O>("light_direction", [](O& o) { o.light_direction.setZero(); });
  ExpectRefused<O>("max_triangle_px", [](O& o) { o.max_triangle_px = 0; });
  ExpectRefused<O>("visibility_px", [](O& o) { o.visibility_px = 0.5; });
}

TEST(RandomSceneOptions, CheckRefusesValuesOutOfRange) {
  using O = RandomSceneOptions;
  O valid;
  valid.textures = {"a.jpg"};
  const auto refused = [&](const std::string& field, const std::function<void(O&)>& bad) {
    testing::ExpectRefused<O>(field, bad, valid);
  };
  refused("distractors", [](O& o) { o.distractors = 1; });
  refused("photos", [](O& o) { o.photos = -1; });
  refused("width", [](O& o) { o.width = 0; });
  refused("fx", [](O& o) { o.fx = 0; });
  refused("max_objects", [](O& o) { o.max_objects = -1; });
  refused("textures", [](O& o) { o.textures.clear(); });
  refused("non_developable", [](O& o) { o.non_developable = 2; });
  refused("max_height_change", [](O& o) { o.max_height_change = -0.1; });
  EXPECT_THROW(RandomSceneSpec(O()), Error);  // no texture
}

}  // namespace
}  // namespace defrecon
