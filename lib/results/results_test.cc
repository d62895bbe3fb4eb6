#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <random>
#include <tuple>

#include "geometry/mesh.h"
#include "results/evaluation.h"
#include "results/ground_truth.h"
#include "results/result_file.h"
#include "results/surface.h"
#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

using testing::TempDir;

// Metric tensor J^T J of the map (u, v) -> 3D by central differences.
Eigen::Matrix2d Metric(const SurfaceModel& s, const Eigen::Vector2d& uv) {
  const double h = 1e-4;
  Eigen::Matrix<double, 3, 2> J;
  J.col(0) = (s.Point(uv + Eigen::Vector2d(h, 0)) - s.Point(uv - Eigen::Vector2d(h, 0))) / (2 * h);
  J.col(1) = (s.Point(uv + Eigen::Vector2d(0, h)) - s.Point(uv - Eigen::Vector2d(0, h))) / (2 * h);
  return J.transpose() * J;
}

TEST(Surface, ConstantCurvatureIsACircularArc) {
  // Bent along u with radius R: X(s) = R sin(s/R), depth towards the front R (1 - cos(s/R)).
  const double R = 150;
  const SurfaceModel s = SurfaceModel::Cylinder({300, 200}, 0, {1.0 / R});
  for (double u : {0.0, 37.0, 150.0, 222.5, 300.0}) {
    const double arc = u - 150;
    const Eigen::Vector3d p = s.Point({u, 80});
    EXPECT_NEAR(p.x(), R * std::sin(arc / R), 1e-9);
    EXPECT_NEAR(p.y(), -20, 1e-9);
    EXPECT_NEAR(p.z(), -R * (1 - std::cos(arc / R)), 1e-9);
  }
}

TEST(Surface, VaryingCurvatureBendIsIsometric) {
  // Arbitrary direction, curvature growing along it: the map must keep the metric I.
  const SurfaceModel s = SurfaceModel::Cylinder({297, 210}, 33, {0.004, 0.006, -0.003});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 297), v(0, 210);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d uv(u(rng), v(rng));
    EXPECT_TRUE(Metric(s, uv).isApprox(Eigen::Matrix2d::Identity(), 1e-6)) << Metric(s, uv);
  }
  // The bend is real: the sheet is far from flat.
  EXPECT_GT(std::abs(s.Point({0, 0}).z() - s.Point({148.5, 105}).z()), 20);
}

TEST(Surface, NormalsArePerpendicularAndFaceTheFront) {
  const SurfaceModel sheet = SurfaceModel::Cylinder({200, 100}, -60, {0.01, 0.005});
  const SurfaceModel field =
      SurfaceModel::Heightfield({200, 150}, {{{100, 75}, 30, 40}, {{40, 40}, -10, 20}});
  // Mapped planes: the normal follows the bend at the mapped point.
  const SurfaceModel stretched =
      SurfaceModel::Cylinder({200, 100}, -60, {0.01, 0.005}, PlaneMap::Stretch({1.3, 0.9}, 40));
  const SurfaceModel conformal = SurfaceModel::Cylinder({200, 100}, -60, {0.01, 0.005},
                                                        PlaneMap::Conformal({200, 100}, 0.3, 10));
  for (const SurfaceModel* s : {&sheet, &field, &stretched, &conformal})
    for (double u : {10.0, 70.0, 150.0})
      for (double v : {5.0, 60.0, 95.0}) {
        const Eigen::Vector2d uv(u, v), h(1e-5, 0), k(0, 1e-5);
        const Eigen::Vector3d du = s->Point(uv + h) - s->Point(uv - h);
        const Eigen::Vector3d dv = s->Point(uv + k) - s->Point(uv - k);
        const Eigen::Vector3d n = s->Normal(uv);
        EXPECT_NEAR(n.norm(), 1, 1e-12);
        EXPECT_NEAR(n.dot(du.normalized()), 0, 1e-6);
        EXPECT_NEAR(n.dot(dv.normalized()), 0, 1e-6);
        // du x dv points to local +z (away from the front) on a flat sheet with v down.
        EXPECT_LT(n.dot(du.cross(dv)), 0);
      }
}

TEST(Surface, DistanceToTheSurfaceAlongTheNormal) {
  GtObject o;
  o.kind = "non-developable";
  o.surface = SurfaceModel::Heightfield({240, 180}, {{{120, 90}, 38, 55}});
  o.pose.R = RotationFromEulerDeg({20, -10, 5});
  o.pose.t = {10, -20, 600};
  for (double d : {-3.0, 0.0, 1.5, 4.0})
    for (double u : {30.0, 120.0, 200.0}) {
      const Eigen::Vector2d uv(u, 70);
      const Eigen::Vector3d x = o.pose.Apply(o.surface.Point(uv) + d * o.surface.Normal(uv));
      EXPECT_NEAR(DistanceToTrueSurface(o, x), std::abs(d), 1e-6) << u << " " << d;
    }
}

GroundTruth MakeTruth() {
  GroundTruth gt;
  gt.image = "p.jpg";
  gt.camera = DefaultCamera(320, 240);
  gt.id_mask = cv::Mat(240, 320, CV_8U, cv::Scalar(0));
  GtObject o;
  o.name = "poster";
  o.id = 1;
  o.kind = "developable";
  o.surface = SurfaceModel::Cylinder({300, 200}, 20, {0.004, 0.002});
  o.pose.R = RotationFromEulerDeg({10, 20, 30});
  o.pose.t = {5, 10, 900};
  o.visibility_mm_per_px = 300.0 / 64;
  o.visibility = cv::Mat(43, 64, CV_8U, cv::Scalar(255));
  o.visibility(cv::Rect(0, 0, 32, 43)).setTo(0);  // left half hidden
  o.visible_fraction = 0.5;
  gt.objects.push_back(o);
  return gt;
}

TEST(GroundTruth, RoundTripAndTrueImagePoints) {
  TempDir tmp;
  const GroundTruth gt = MakeTruth();
  WriteGroundTruth(tmp / "p", gt);
  const GroundTruth back = ReadGroundTruth(tmp / "p");
  ASSERT_EQ(back.objects.size(), 1u);
  const GtObject& o = back.objects[0];
  EXPECT_TRUE(o.pose.R.isApprox(gt.objects[0].pose.R, 1e-12));
  EXPECT_EQ(o.surface.curvature_per_mm(), gt.objects[0].surface.curvature_per_mm());
  const Eigen::Vector2d seen(250, 100), hidden(50, 100);
  EXPECT_NEAR((TrueSurfacePoint(o, seen) - TrueSurfacePoint(gt.objects[0], seen)).norm(), 0, 1e-9);
  EXPECT_FALSE(TrueImagePoint(back, o, hidden).has_value());
  ASSERT_TRUE(TrueImagePoint(back, o, seen).has_value());
  const Eigen::Vector3d X = TrueSurfacePoint(o, seen);
  const Eigen::Vector2d p = *TrueImagePoint(back, o, seen);
  EXPECT_NEAR(p.x(), back.camera.fx() * X.x() / X.z() + back.camera.cx(), 1e-9);
  EXPECT_NEAR(p.y(), back.camera.fy() * X.y() / X.z() + back.camera.cy(), 1e-9);
}

TEST(GroundTruth, BadFieldsAreNamed) {
  TempDir tmp;
  WriteGroundTruth(tmp / "p", MakeTruth());
  Json j = ReadJsonFile(tmp / "p" / kGroundTruthFile);
  j["objects"][0]["pose"]["R"][0][0] = 3.0;
  WriteJsonFile(tmp / "p" / kGroundTruthFile, j);
  testing::ExpectError([&] { ReadGroundTruth(tmp / "p"); }, "objects[0].pose.R");
}

// A result whose mesh is the truth itself, then the same with a known perturbation.
TEST(Evaluation, TruthScoresZeroAndAKnownOffsetScoresItself) {
  TempDir tmp;
  const GroundTruth gt = MakeTruth();
  WriteGroundTruth(tmp / "gt" / "p", gt);
  const GtObject& truth = gt.objects[0];
  TriMesh mesh = MakeGridMesh(300, 200, 10);
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    mesh.vertices[i] = TrueSurfacePoint(truth, mesh.uv[i].cast<double>()).cast<float>();
  ImageResult r;
  r.image = "p.jpg";
  r.camera = gt.camera;
  r.objects.push_back({"poster", "developable", 0.9, 100, 80, "poster.ply", 0.5, {}});
  r.rejected.push_back({"other", "too few inliers", {{"inliers", 3}}});
  r.timings_ms = {{"recognize", 12.5}, {"reconstruct", 40}};
  WriteResultFolder(tmp / "out" / "p", r, {{"poster", mesh}});
  Evaluation e = EvaluateFolders(tmp / "out", tmp / "gt");
  ASSERT_EQ(e.objects.size(), 1u);
  EXPECT_EQ(e.true_positives, 1);
  EXPECT_EQ(e.false_positives, 0);
  EXPECT_LT(e.objects[0].rmse_mm, 1e-3);  // float storage of ~900 mm coordinates
  EXPECT_GT(e.objects[0].visible_vertices, 0);
  EXPECT_LT(e.objects[0].visible_vertices, static_cast<int>(mesh.NumVertices()));
  ASSERT_EQ(e.stages.size(), 2u);
  EXPECT_EQ(e.stages[1].stage, "reconstruct");
  EXPECT_DOUBLE_EQ(e.stages[1].mean_ms, 40);

  // Every vertex moved 2 mm along the camera's x axis, and one visible vertex by 30 mm.
  TriMesh moved = mesh;
  int visible = 0;
  size_t far = 0;
  for (size_t i = 0; i < moved.NumVertices(); ++i) {
    moved.vertices[i].x() += 2.0f;
    if (IsVisible(truth, mesh.uv[i].cast<double>())) ++visible, far = i;
  }
  moved.vertices[far].y() += 30.0f;
  WriteResultFolder(tmp / "out" / "p", r, {{"poster", moved}});
  e = EvaluateFolders(tmp / "out", tmp / "gt");
  const double expected_rmse = std::sqrt((4.0 * visible + 900.0) / visible);
  EXPECT_NEAR(e.objects[0].rmse_mm, expected_rmse, 1e-3);
  EXPECT_NEAR(e.objects[0].median_mm, 2.0, 1e-3);
  EXPECT_NEAR(e.objects[0].rmse_percent(), 100 * expected_rmse / std::hypot(300, 200), 1e-3);

  // A spurious object and a missed one.
  r.objects[0].name = "ghost";
  r.objects[0].mesh = "ghost.ply";
  WriteResultFolder(tmp / "out" / "p", r, {{"ghost", mesh}});
  e = EvaluateFolders(tmp / "out", tmp / "gt");
  EXPECT_EQ(e.false_positives, 1);
  EXPECT_EQ(e.false_negatives, 1);
  EXPECT_DOUBLE_EQ(e.precision(), 0);
  EXPECT_DOUBLE_EQ(e.recall(), 0);
}

// A mesh whose error grows along u and whose quality falls along u: quality ranks the vertices
// exactly as minus the error does (Spearman 1); with quality rising instead, -1. The
// confidence and verdict of result.json reach the evaluation, and the bands count them.
TEST(Evaluation, ConfidenceAndVertexQualityAreScoredAgainstTheErrors) {
  TempDir tmp;
  const GroundTruth gt = MakeTruth();
  WriteGroundTruth(tmp / "gt" / "p", gt);
  TriMesh mesh = MakeGridMesh(300, 200, 10);
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    const Eigen::Vector2d uv = mesh.uv[i].cast<double>();
    mesh.vertices[i] = TrueSurfacePoint(gt.objects[0], uv).cast<float>();
    mesh.vertices[i].z() += static_cast<float>(0.02 * uv.x() + 0.0001 * uv.y());
    mesh.quality.push_back(static_cast<float>(1 - uv.x() / 400 - uv.y() / 1e6));
  }
  ImageResult r;
  r.image = "p.jpg";
  r.camera = gt.camera;
  r.objects.push_back({"poster",
                       "developable",
                       0.9,
                       100,
                       80,
                       "poster.ply",
                       0.5,
                       {{"confidence", 0.25}, {"verdict", "doubtful"}}});
  WriteResultFolder(tmp / "out" / "p", r, {{"poster", mesh}});
  Evaluation e = EvaluateFolders(tmp / "out", tmp / "gt");
  ASSERT_EQ(e.objects.size(), 1u);
  EXPECT_DOUBLE_EQ(e.objects[0].confidence, 0.25);
  EXPECT_EQ(e.objects[0].verdict, "doubtful");
  EXPECT_EQ(e.objects[0].vertex_quality_error.size(),
            static_cast<size_t>(e.objects[0].visible_vertices));
  EXPECT_NEAR(e.objects[0].quality_spearman, 1.0, 1e-9);
  for (float& q : mesh.quality) q = 1 - q;
  WriteResultFolder(tmp / "out" / "p", r, {{"poster", mesh}});
  e = EvaluateFolders(tmp / "out", tmp / "gt");
  EXPECT_NEAR(e.objects[0].quality_spearman, -1.0, 1e-9);

  // Bands: over 2%, 1-2% and under 1% of the diagonal; objects without confidence ignored.
  Evaluation bands;
  const double d = 100;
  for (const auto& [rmse, verdict, confidence] :
       std::vector<std::tuple<double, const char*, double>>{{3, "doubtful", 0.1},
                                                            {2.5, "good", 0.9},
                                                            {1.5, "doubtful", 0.4},
                                                            {0.5, "good", 0.95},
                                                            {0.2, "doubtful", 0.45},
                                                            {0.1, "", -1}}) {
    ObjectError o;
    o.diagonal_mm = d;
    o.rmse_mm = rmse;
    o.verdict = verdict;
    o.confidence = confidence;
    bands.objects.push_back(o);
  }
  const ConfidenceEvaluation c = EvaluateConfidence(bands);
  EXPECT_EQ(c.objects, 5);
  EXPECT_EQ(c.bad, 2);
  EXPECT_EQ(c.bad_doubtful, 1);
  EXPECT_EQ(c.fair, 1);
  EXPECT_EQ(c.fair_doubtful, 1);
  EXPECT_EQ(c.good, 2);
  EXPECT_EQ(c.good_doubtful, 1);
  EXPECT_NE(EvaluationTable(bands).find("1 of 2 over 2% (50%)"), std::string::npos)
      << EvaluationTable(bands);
}

// Must show, on analytic cases: a reconstruction that is the truth scaled by 1.05 about the
// camera centre is only off by scale (s* = 1/1.05, 5% centroid error, no rotation); a
// translated one has the translation's centroid error; a rotated one the rotation.
TEST(Evaluation, ScaleAlignedAndRigidErrorsOfKnownTransforms) {
  const GtObject truth = MakeTruth().objects[0];
  const TriMesh mesh = MakeGridMesh(300, 200, 10);
  const auto transformed = [&](const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& f) {
    TriMesh m = mesh;
    for (size_t i = 0; i < m.NumVertices(); ++i)
      m.vertices[i] = f(TrueSurfacePoint(truth, m.uv[i].cast<double>())).cast<float>();
    return m;
  };
  ObjectError e = EvaluateMesh(truth, transformed([](const Eigen::Vector3d& x) { return x; }));
  EXPECT_NEAR(e.scale, 1, 1e-6);
  EXPECT_LT(e.rmse_scale_aligned_mm, 1e-3);
  EXPECT_LT(e.centroid_error_percent, 1e-4);
  EXPECT_LT(e.rotation_error_deg, 1e-3);

  e = EvaluateMesh(truth, transformed([](const Eigen::Vector3d& x) { return 1.05 * x; }));
  EXPECT_GT(e.rmse_mm, 40);  // ~5% of ~900 mm
  EXPECT_NEAR(e.scale, 1 / 1.05, 1e-6);
  EXPECT_LT(e.rmse_scale_aligned_mm, 1e-3);
  EXPECT_NEAR(e.rmse_scale_aligned_percent(), 100 * e.rmse_scale_aligned_mm / std::hypot(300, 200),
              1e-12);
  EXPECT_NEAR(e.centroid_error_percent, 5, 1e-4);
  EXPECT_LT(e.rotation_error_deg, 1e-3);

  // The visible vertices' true centroid, for the translation's expected relative error.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    if (IsVisible(truth, mesh.uv[i].cast<double>()))
      centroid += TrueSurfacePoint(truth, mesh.uv[i].cast<double>()), ++n;
  centroid /= n;
  const Eigen::Vector3d shift(6, -8, 24);
  e = EvaluateMesh(truth, transformed([&](const Eigen::Vector3d& x) { return x + shift; }));
  EXPECT_NEAR(e.rmse_mm, shift.norm(), 1e-3);
  EXPECT_NEAR(e.centroid_error_percent, 100 * shift.norm() / centroid.norm(), 1e-4);
  EXPECT_LT(e.rotation_error_deg, 1e-3);

  const Eigen::Matrix3d turn = RotationFromEulerDeg({0, 3, 0});
  e = EvaluateMesh(truth, transformed([&](const Eigen::Vector3d& x) {
                     return Eigen::Vector3d(centroid + turn * (x - centroid));
                   }));
  EXPECT_NEAR(e.rotation_error_deg, 3, 1e-3);
  EXPECT_LT(e.centroid_error_percent, 1e-4);
}

// Non-developable: the scale is searched (golden section), the true points are the closest.
TEST(Evaluation, ScaleAlignedErrorOfAScaledHeightfield) {
  GtObject truth;
  truth.name = "cushion";
  truth.kind = "non-developable";
  truth.surface = SurfaceModel::Heightfield({240, 180}, {{{120, 90}, 38, 55}});
  truth.pose.R = RotationFromEulerDeg({-30, 10, 5});
  truth.pose.t = {10, -20, 600};
  truth.visibility_mm_per_px = 240.0 / 64;
  truth.visibility = cv::Mat(48, 64, CV_8U, cv::Scalar(255));
  truth.visible_fraction = 1;
  // Vertices well inside the footprint, so their scaled copies' closest points are too.
  TriMesh mesh = MakeGridMesh(160, 120, 10);
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    mesh.vertices[i] =
        (1.05 * TrueSurfacePoint(truth, mesh.uv[i].cast<double>() + Eigen::Vector2d(40, 30)))
            .cast<float>();
  const ObjectError e = EvaluateMesh(truth, mesh);
  EXPECT_GT(e.rmse_mm, 5);
  EXPECT_NEAR(e.scale, 1 / 1.05, 1e-4);
  EXPECT_LT(e.rmse_scale_aligned_mm, 0.05);
  EXPECT_LT(e.rmse_scale_aligned_mm, 0.01 * e.rmse_mm);
}

// Must show: a stretched or conformally mapped sheet survives the ground-truth file exactly.
TEST(GroundTruth, PlaneMapsRoundTrip) {
  TempDir tmp;
  for (const PlaneMap& map :
       {PlaneMap::Stretch({1.08, 1.03}, 25), PlaneMap::Conformal({300, 200}, 0.05, -40)}) {
    GroundTruth gt = MakeTruth();
    GtObject& o = gt.objects[0];
    o.surface = SurfaceModel::Cylinder({300, 200}, 20, {0.004, 0.002}, map);
    WriteGroundTruth(tmp / "p", gt);
    const GtObject back = ReadGroundTruth(tmp / "p").objects[0];
    EXPECT_EQ(back.surface.plane_map().type, map.type);
    for (const Eigen::Vector2d& uv :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(300, 200), Eigen::Vector2d(77, 150)})
      EXPECT_NEAR((TrueSurfacePoint(back, uv) - TrueSurfacePoint(o, uv)).norm(), 0, 1e-9);
    // Mapped: the corner is not where the isometric sheet's is.
    const SurfaceModel plain = SurfaceModel::Cylinder({300, 200}, 20, {0.004, 0.002});
    EXPECT_GT((back.surface.Point({300, 200}) - plain.Point({300, 200})).norm(), 3);
  }
}

TEST(ResultFile, RoundTripKeepsExtraFieldsAndRejectsBadOnes) {
  TempDir tmp;
  ImageResult r;
  r.image = "images/a.jpg";
  r.camera = DefaultCamera(640, 480);
  r.objects.push_back(
      {"box", "developable", 0.7, 50, 40, "box.ply", 0.8, {{"analytic_rms_px", 2.5}}});
  r.timings_ms = {{"features", 100}};
  WriteResultFolder(tmp / "a", r, {{"box", MakeGridMesh(100, 50, 10)}});
  const ImageResult back = ReadResultFolder(tmp / "a");
  ASSERT_EQ(back.objects.size(), 1u);
  EXPECT_EQ(back.objects[0].extra["analytic_rms_px"], 2.5);
  EXPECT_EQ(back.objects[0].inliers, 40);
  EXPECT_EQ(ReadResultMesh(tmp / "a", back.objects[0]).NumVertices(),
            MakeGridMesh(100, 50, 10).NumVertices());

  Json j = ResultToJson(r);
  j["objects"][0]["inliers"] = 60;
  try {
    ResultFromJson(j, "a/result.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0].inliers"), std::string::npos);
  }
  j = ResultToJson(r);
  j["timings_ms"]["features"] = "fast";
  EXPECT_THROW(ResultFromJson(j, "a/result.json"), Error);
  // fuzz_result: a camera 1e10 pixels wide was cast to int (undefined behaviour); counts up to
  // RequireNumber's 1e12 the same.
  for (const auto& [pointer, value, field] :
       std::vector<std::tuple<std::string, double, std::string>>{
           {"/camera/width", 1e10, "camera.width/height: expected 1 to 65535 pixels"},
           {"/camera/height", 0.5, "camera.width/height: expected 1 to 65535 pixels"},
           {"/objects/0/matches", 3e9, "objects[0].matches: expected a count"}}) {
    j = ResultToJson(r);
    j[Json::json_pointer(pointer)] = value;
    testing::ExpectError([&] { ResultFromJson(j, "a/result.json"); }, "a/result.json: " + field);
  }
  // A self-calibrated focal length round-trips; a non-positive one is refused by name.
  EXPECT_FALSE(ResultFromJson(ResultToJson(r), "a/result.json").focal_estimate.has_value());
  r.focal_estimate = FocalEstimate{960, 2461.3, 1.052, 2490};
  const ImageResult focal = ResultFromJson(ResultToJson(r), "a/result.json");
  ASSERT_TRUE(focal.focal_estimate.has_value());
  EXPECT_EQ(focal.focal_estimate->sampled_px, 2461.3);
  EXPECT_EQ(focal.focal_estimate->spread_factor, 1.052);
  EXPECT_EQ(focal.focal_estimate->profile_px, 0);  // no profile walked: none written
  EXPECT_FALSE(ResultToJson(r)["focal_estimate"].contains("profile_px"));
  r.focal_estimate->profile_px = 2475.5;
  r.focal_estimate->profile_steps = 3;
  const ImageResult walked = ResultFromJson(ResultToJson(r), "a/result.json");
  EXPECT_EQ(walked.focal_estimate->profile_px, 2475.5);
  EXPECT_EQ(walked.focal_estimate->profile_steps, 3);
  EXPECT_EQ(walked.focal_estimate->sigma_factor, 0);  // unknown: none written
  EXPECT_FALSE(ResultToJson(r)["focal_estimate"].contains("sigma_factor"));
  r.focal_estimate->sigma_factor = 1.0041;
  EXPECT_EQ(ResultFromJson(ResultToJson(r), "a/result.json").focal_estimate->sigma_factor, 1.0041);
  j = ResultToJson(r);
  j["focal_estimate"]["sigma_factor"] = 0.99;
  testing::ExpectError(
      [&] { ResultFromJson(j, "a/result.json"); },
      "a/result.json: focal_estimate.sigma_factor: expected a factor of at least 1");
  j = ResultToJson(r);
  j["focal_estimate"]["profile_steps"] = -1;
  testing::ExpectError([&] { ResultFromJson(j, "a/result.json"); },
                       "a/result.json: focal_estimate.profile_steps: expected a count");
  j = ResultToJson(r);
  j["focal_estimate"]["refined_px"] = -3;
  testing::ExpectError([&] { ResultFromJson(j, "a/result.json"); },
                       "a/result.json: focal_estimate.refined_px: expected > 0");
  r.focal_estimate.reset();
  // A missing mesh leaves the old folder untouched.
  EXPECT_THROW(WriteResultFolder(tmp / "a", r, {}), Error);
  EXPECT_TRUE(fs::exists(tmp / "a" / "box.ply"));
}

// The reader of what EvaluationToJson writes: the errors per (photo, object).
TEST(EvaluationFile, ReadsTheObjectsErrorsAndNamesWhatIsWrong) {
  testing::TempDir tmp;
  WriteFileAtomic(tmp / "e.json",
                  R"({"objects": [{"image": "p00", "name": "poster", "rmse_mm": 1.5,
                      "rmse_percent": 0.4, "median_percent": 0.3, "rmse_scale_aligned_percent": 0.35, "kind": "developable"}]})");
  const auto errors = ReadEvaluationErrors(tmp / "e.json");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors.at({"p00", "poster"}).rmse_percent, 0.4);
  WriteFileAtomic(tmp / "bad.json", R"({"objects": [{"image": "p00", "name": "poster"}]})");
  testing::ExpectError([&] { ReadEvaluationErrors(tmp / "bad.json"); },
                       "bad.json: objects[0]: rmse_mm: missing");
  WriteFileAtomic(tmp / "summary.json", R"({"photos": 3})");
  testing::ExpectError([&] { ReadEvaluationErrors(tmp / "summary.json"); }, "objects: missing");
}

}  // namespace
}  // namespace defrecon
