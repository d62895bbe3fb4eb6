#include "sft/photometric.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "option_checks.h"
#include "sft/refinement.h"
#include "sft/rolled_start.h"
#include "testing.h"

namespace defrecon {
namespace {

// A 240 x 180 mm sheet textured with a real photo at 2 px/mm, seen by a 1000 px camera from
// 600 mm, tilted; the photo rendered by the exact homography of the plane (the truth).
struct PlanarScene {
  TriMesh mesh = MakeGridMesh(240, 180, 12);
  cv::Mat texture;
  double px_per_mm = 2;
  Eigen::Matrix3d K;
  Eigen::Matrix3d R;
  Eigen::Vector3d t{-20, 10, 600};
  cv::Mat photo;
  std::vector<Eigen::Vector3d> truth;

  explicit PlanarScene(double gain = 0.8, double bias = 12) {
    K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
    R = Eigen::AngleAxisd(0.35, Eigen::Vector3d(1, 0.4, 0).normalized()).toRotationMatrix();
    cv::Mat image =
        cv::imread(testing::SampleData("textures/fruits.jpg").string(), cv::IMREAD_GRAYSCALE);
    cv::resize(image, texture, cv::Size(480, 360), 0, 0, cv::INTER_AREA);
    // Texture pixel (x, y) is P = ((x + 0.5), (y + 0.5)) / px_per_mm; the sheet at z = 0.
    Eigen::Matrix3d to_mm;
    to_mm << 1 / px_per_mm, 0, 0.5 / px_per_mm, 0, 1 / px_per_mm, 0.5 / px_per_mm, 0, 0, 1;
    Eigen::Matrix3d plane;
    plane << R.col(0), R.col(1), t;
    const Eigen::Matrix3d H = K * plane * to_mm;
    cv::Mat h(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) h.at<double>(r, c) = H(r, c);
    cv::Mat rendered;
    cv::warpPerspective(texture, rendered, h, cv::Size(1280, 720), cv::INTER_LINEAR,
                        cv::BORDER_CONSTANT, cv::Scalar(40));
    rendered.convertTo(photo, CV_8U, gain, bias);
    for (const auto& v : mesh.vertices) truth.push_back(R * v.cast<double>() + t);
  }
  // A few matches, every `step`-th face, with pixel noise sigma.
  std::vector<MeshObservation> Matches(size_t step = 40, double sigma = 0) const {
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0, sigma > 0 ? sigma : 1);
    std::vector<MeshObservation> out;
    for (size_t f = 0; f < mesh.NumFaces(); f += step) {
      MeshObservation o{static_cast<int>(f), Eigen::Vector3d(1, 1, 1) / 3, {}};
      const Eigen::Vector3d p = K * PointOn(mesh, truth, o);
      o.pixel = p.head<2>() / p.z();
      if (sigma > 0) o.pixel += Eigen::Vector2d(noise(rng), noise(rng));
      out.push_back(o);
    }
    return out;
  }
};

TEST(Photometric, SamplesTheTexturesEdgesAtThePhotosScale) {
  const PlanarScene s;
  const double scale = ProjectedScale(s.mesh, s.truth, s.K);
  // 1000 px at 600 mm: about 1.67 px/mm, less where the tilt foreshortens.
  EXPECT_GT(scale, 1.3);
  EXPECT_LT(scale, 1.9);
  PhotometricOptions options;
  const std::vector<TextureSample> samples =
      SampleTexture(s.mesh, s.texture, s.px_per_mm, scale, options);
  EXPECT_GT(samples.size(), 300u);
  EXPECT_LE(samples.size(), static_cast<size_t>(options.max_samples));
  for (const TextureSample& t : samples) {
    ASSERT_GE(t.face, 0);
    ASSERT_LT(t.face, static_cast<int>(s.mesh.NumFaces()));
    EXPECT_NEAR(t.barycentric.sum(), 1.0, 1e-5);
    EXPECT_GE(t.intensity, 0);
    EXPECT_LE(t.intensity, 255);
  }
  // A plain texture has no edge to align.
  EXPECT_TRUE(
      SampleTexture(s.mesh, cv::Mat(360, 480, CV_8U, cv::Scalar(128)), s.px_per_mm, scale, options)
          .empty());
}

TEST(Photometric, AlignsASheetWithFewNoisyMatchesBetterThanTheMatchesAlone) {
  // 15 matches with 2 px of noise; the start shifted 2 mm (about 3 px) and turned by 1
  // degree. The photo's gain and bias are unknown to the refinement. First: the photometric
  // energy is far lower at the truth than at the start (the texture mapped as the photo
  // shows it).
  const PlanarScene s;
  const std::vector<MeshObservation> matches = s.Matches(40, 2.0);
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(1.0 * 3.14159265358979 / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> start;
  const Eigen::Vector3d centre = s.R * Eigen::Vector3d(120, 90, 0) + s.t;
  for (const auto& v : s.truth)
    start.push_back(turn * (v - centre) + centre + Eigen::Vector3d(2, -1, 0));
  PhotometricOptions options;
  const PhotometricImage photo(s.photo, options.photo_blur_px);
  const std::vector<TextureSample> samples =
      SampleTexture(s.mesh, s.texture, s.px_per_mm, ProjectedScale(s.mesh, start, s.K), options);
  const std::vector<char> visible =
      VisibleSamples(s.mesh, start, samples, matches, s.K, photo.width(), photo.height());
  ASSERT_GT(std::count(visible.begin(), visible.end(), 1), 300);
  auto energy = [&](const std::vector<Eigen::Vector3d>& shape) {
    ceres::Problem problem;
    std::vector<Eigen::Vector3d> x = shape;
    std::vector<double> unused;
    AddPhotometricEnergy(s.mesh, x, samples, visible, photo, s.K, options, 1.0, unused, problem);
    double cost = 0;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    return cost;
  };
  EXPECT_LT(energy(s.truth), 0.05 * energy(start));
  // Both solved to convergence: what each term determines, not how fast.
  RefineOptions refine;
  refine.max_iterations = 300;
  refine.function_tolerance = 1e-8;
  RefineReport matched_report, report;
  const std::vector<Eigen::Vector3d> matched =
      RefineShape(s.mesh, start, matches, s.K, refine, &matched_report);
  std::vector<double> shading;
  refine.extra_energy = [&](std::vector<Eigen::Vector3d>& x, double n, ceres::Problem& problem) {
    AddPhotometricEnergy(s.mesh, x, samples, visible, photo, s.K, options, n, shading, problem);
  };
  const std::vector<Eigen::Vector3d> aligned =
      RefineShape(s.mesh, start, matches, s.K, refine, &report);
  // Where each vertex projects, against the truth's.
  auto image_rms = [&](const std::vector<Eigen::Vector3d>& x) {
    double sum = 0;
    for (size_t i = 0; i < x.size(); ++i) {
      const Eigen::Vector3d a = s.K * x[i], b = s.K * s.truth[i];
      sum += (a.head<2>() / a.z() - b.head<2>() / b.z()).squaredNorm();
    }
    return std::sqrt(sum / x.size());
  };
  std::printf(
      "15 matches with 2 px noise: vertices %.2f px from the truth's projections at the start, "
      "%.3f px refined on them, %.3f px with the texture (RMSE %.2f / %.2f mm); shading %.3f + "
      "n . (%.3f %.3f %.3f), bias %.1f\n",
      image_rms(start), image_rms(matched), image_rms(aligned), RmsDistance(matched, s.truth),
      RmsDistance(aligned, s.truth), shading[0], shading[1], shading[2], shading[3], shading[4]);
  EXPECT_GT(image_rms(start), 3.0);
  // With so few matches the sheet bends freely where none is (its vertices there drift); the
  // texture holds where it has edges.
  EXPECT_LT(image_rms(aligned), 0.75 * image_rms(matched));
  EXPECT_LT(RmsDistance(aligned, s.truth), RmsDistance(matched, s.truth));
  // A flat sheet shades uniformly: the intercept and the normal's part together come to the
  // photo's gain, the bias to its bias.
  ASSERT_EQ(shading.size(), 5u);
  const Eigen::Vector3d n = -(s.R.col(2));  // towards the camera
  const double gain = shading[0] + Eigen::Vector3d(shading[1], shading[2], shading[3]).dot(n);
  EXPECT_NEAR(gain, 0.8, 0.05);
  EXPECT_NEAR(shading[4], 12, 5);
}

TEST(Photometric, ASheetRolledIntoATubeShowsOnlyItsNearSide) {
  const PlanarScene s;
  // The sheet rolled by a full turn about an axis across u, then moved in front of the camera
  // with the axis across the view: its far half turns away.
  std::vector<Eigen::Vector3d> tube = RollTemplate(s.mesh, 0, 2 * 3.14159265358979);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : tube) mean += v / tube.size();
  for (auto& v : tube) v = v - mean + Eigen::Vector3d(0, 0, 500);
  PhotometricOptions options;
  const std::vector<TextureSample> samples =
      SampleTexture(s.mesh, s.texture, s.px_per_mm, ProjectedScale(s.mesh, tube, s.K), options);
  // Matches on the near side, which is what a photo of it would give.
  std::vector<MeshObservation> near;
  for (size_t f = 0; f < s.mesh.NumFaces(); ++f) {
    MeshObservation o{static_cast<int>(f), Eigen::Vector3d(1, 1, 1) / 3, {}};
    if (PointOn(s.mesh, tube, o).z() < 500 - 20) near.push_back(o);
  }
  ASSERT_FALSE(near.empty());
  const std::vector<char> visible = VisibleSamples(s.mesh, tube, samples, near, s.K, 1280, 720);
  size_t shown = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!visible[i]) continue;
    ++shown;
    const auto& f = s.mesh.faces[samples[i].face];
    const Eigen::Vector3d X = samples[i].barycentric[0] * tube[f[0]] +
                              samples[i].barycentric[1] * tube[f[1]] +
                              samples[i].barycentric[2] * tube[f[2]];
    EXPECT_LT(X.z(), 500) << "a sample on the far side of the tube is shown";
  }
  // Half the tube faces the camera, less the grazing parts at its silhouette.
  EXPECT_GT(shown, samples.size() * 3 / 10);
  EXPECT_LT(shown, samples.size() / 2);
}

TEST(Photometric, AnotherObjectInFrontHidesWhatItCoversAndNothingBehindIt) {
  const PlanarScene s;
  PhotometricOptions options;
  const std::vector<TextureSample> samples =
      SampleTexture(s.mesh, s.texture, s.px_per_mm, ProjectedScale(s.mesh, s.truth, s.K), options);
  const std::vector<MeshObservation> matches = s.Matches(10);
  // A board parallel to the image at depth z over the photo's left half (x < 640 px), in the
  // camera frame.
  const auto board = [](double z) {
    TriMesh m = MakeGridMesh(1000, 1000, 50);
    for (auto& v : m.vertices) v = Eigen::Vector3f(v.x() - 1000, v.y() - 500, 0) * (z / 400.0f);
    for (auto& v : m.vertices) v.z() = static_cast<float>(z);
    return m;
  };
  const std::vector<char> alone = VisibleSamples(s.mesh, s.truth, samples, matches, s.K, 1280, 720);
  const TriMesh front = board(400), behind = board(900);
  int occluded = -1;
  const std::vector<char> covered =
      VisibleSamples(s.mesh, s.truth, samples, matches, s.K, 1280, 720, {&front}, &occluded);
  int left = 0, shown = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector3d q =
        s.K * PointOn(s.mesh, s.truth, samples[i].face, samples[i].barycentric);
    const double x = q.x() / q.z();
    if (!alone[i]) continue;
    ++shown;
    // Samples well inside either half; a cell of the half-resolution depth map at the border.
    if (x < 636) {
      ++left;
      EXPECT_FALSE(covered[i]) << "a sample under the board at x = " << x << " is shown";
    } else if (x > 644) {
      EXPECT_TRUE(covered[i]) << "a sample beside the board at x = " << x << " is hidden";
    }
  }
  ASSERT_GT(left, 50);
  ASSERT_GT(shown - left, 50);
  EXPECT_NEAR(occluded, left, 10);
  int none = -1;
  EXPECT_EQ(VisibleSamples(s.mesh, s.truth, samples, matches, s.K, 1280, 720, {&behind}, &none),
            alone);
  EXPECT_EQ(none, 0);
}

TEST(PhotometricOptions, ExtensibleObjectsAlwaysOthersWithFewInliersOnRequest) {
  PhotometricOptions o;
  EXPECT_TRUE(o.Applies(DeformationKind::kExtensible, 5000));
  EXPECT_FALSE(o.Applies(DeformationKind::kIsometric, 10));
  EXPECT_FALSE(o.Applies(DeformationKind::kRigid, 10));
  o.enabled = true;
  EXPECT_TRUE(o.Applies(DeformationKind::kIsometric, o.max_inliers));
  EXPECT_FALSE(o.Applies(DeformationKind::kIsometric, o.max_inliers + 1));
  EXPECT_TRUE(o.Applies(DeformationKind::kConformal, 10));
  EXPECT_FALSE(o.Applies(DeformationKind::kRigid, 10));
  o.enabled = false;
  o.extensible = false;
  EXPECT_FALSE(o.Applies(DeformationKind::kExtensible, 10));
}

TEST(PhotometricOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  ExpectRefused<PhotometricOptions>("weight", [](PhotometricOptions& o) { o.weight = -1; });
  ExpectRefused<PhotometricOptions>("intensity_sigma",
                                    [](PhotometricOptions& o) { o.intensity_sigma = 0; });
  ExpectRefused<PhotometricOptions>("huber", [](PhotometricOptions& o) { o.huber = 0; });
  ExpectRefused<PhotometricOptions>("max_samples",
                                    [](PhotometricOptions& o) { o.max_samples = 0; });
  ExpectRefused<PhotometricOptions>("photo_blur_px",
                                    [](PhotometricOptions& o) { o.photo_blur_px = -1; });
  ExpectRefused<PhotometricOptions>("min_gradient",
                                    [](PhotometricOptions& o) { o.min_gradient = -1; });
  ExpectRefused<PhotometricOptions>("max_iterations",
                                    [](PhotometricOptions& o) { o.max_iterations = 0; });
  ExpectRefused<PhotometricOptions>("max_inliers",
                                    [](PhotometricOptions& o) { o.max_inliers = -1; });
  ExpectRefused<PhotometricOptions>("shading_sigma",
                                    [](PhotometricOptions& o) { o.shading_sigma = 0; });
}

}  // namespace
}  // namespace defrecon
