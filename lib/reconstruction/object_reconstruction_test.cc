#include "reconstruction/object_reconstruction.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <random>

#include "option_checks.h"
#include "reconstruction/photo_reconstruction.h"
#include "util/error.h"
#include "warp/tps_warp.h"

namespace defrecon {
namespace {

const Eigen::Matrix3d kRotation =
    Eigen::AngleAxisd(0.5, Eigen::Vector3d(1.0, 0.3, 0.1).normalized()).toRotationMatrix();
const Eigen::Vector3d kTranslation(-20, 10, 520);

struct Case {
  TriMesh templ;
  std::vector<Eigen::Vector3f> face_metric;  // empty: developable
  std::vector<Eigen::Vector3d> truth;        // per template vertex, camera frame
  ObjectFeatures features;
  WarpResult warp;
  Camera camera;
};

// Features where `seen(uv)`, imaged through `shape` (template vertex -> camera frame, applied
// to the barycentric interpolation of T, i.e. exact on the mesh) with noise_px of noise.
Case MakeCase(bool non_developable,
              const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& shape,
              const std::function<bool(const Eigen::Vector2f&)>& seen, size_t matches = 800,
              double noise_px = 0.5) {
  Case c;
  c.templ = MakeGridMesh(200, 150, 10);
  if (non_developable) {
    for (size_t i = 0; i < c.templ.NumVertices(); ++i) {
      const Eigen::Vector2d p = c.templ.uv[i].cast<double>();
      c.templ.vertices[i].z() =
          static_cast<float>(30 * std::exp(-(p - Eigen::Vector2d(100, 75)).squaredNorm() / 2500));
    }
    c.face_metric = FaceMetrics(c.templ);
  }
  for (const Eigen::Vector3f& v : c.templ.vertices) c.truth.push_back(shape(v.cast<double>()));
  c.camera.width = 1280;
  c.camera.height = 720;
  c.camera.K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  c.camera.source = "test";
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> face(0, static_cast<int>(c.templ.NumFaces()) - 1);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<Eigen::Vector2d> uv, px;
  while (uv.size() < matches) {
    const int f = face(rng);
    double a = unit(rng), b = unit(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const Eigen::Vector3d bary(1 - a - b, a, b);
    const Eigen::Vector3i& tri = c.templ.faces[static_cast<size_t>(f)];
    Eigen::Vector2f p = Eigen::Vector2f::Zero();
    Eigen::Vector3d X = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      p += static_cast<float>(bary(k)) * c.templ.uv[tri(k)];
      X += bary(k) * c.truth[tri(k)];
    }
    if (!seen(p)) continue;
    const Eigen::Vector3d x = c.camera.K * X;
    const Eigen::Vector2d pixel = x.head<2>() / x.z() + Eigen::Vector2d(noise(rng), noise(rng));
    Keypoint k;
    k.x = p.x();
    k.y = p.y();
    c.features.keypoints.push_back(k);
    c.features.locations.push_back({f, bary.cast<float>()});
    WarpMatch m;
    m.object_feature = static_cast<int>(uv.size());
    m.uv = p.cast<double>();
    m.px = m.px_undistorted = pixel;
    c.warp.inliers.push_back(m);
    uv.push_back(m.uv);
    px.push_back(pixel);
  }
  c.warp.has_warp = true;
  c.warp.status = WarpStatus::kAccepted;
  c.warp.box_min = {0, 0};
  c.warp.box_max = {200, 150};
  c.warp.warp = FitTps(MakeTpsGrid(c.warp.box_min, c.warp.box_max, 8), uv, px, {}).warp;
  return c;
}

// ReconstructObject on a case.
ObjectReconstruction Reconstruct(const Case& c, const ReconstructionOptions& o,
                                 const Deformation& deformation = {}) {
  return ReconstructObject(c.templ, c.face_metric, c.features, c.warp, c.camera, o, deformation);
}

double Rmse(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& truth,
            const std::function<bool(const Eigen::Vector2f&)>& where) {
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < truth.size(); ++i)
    if (where(mesh.uv[i])) sum += (mesh.vertices[i].cast<double>() - truth[i]).squaredNorm(), ++n;
  return std::sqrt(sum / n);
}

const auto kRigid = [](const Eigen::Vector3d& t) -> Eigen::Vector3d {
  return kRotation * (t - Eigen::Vector3d(100, 75, 0)) + kTranslation;
};
// Matches only right of u = 70 mm: the bump's left flank has none.
const auto kRightPart = [](const Eigen::Vector2f& uv) { return uv.x() > 70; };
const auto kLeftPart = [](const Eigen::Vector2f& uv) { return uv.x() < 50; };

// A rolled sheet (R = 120 mm) seen through a calibrated camera.
const auto kRolled = [](const Eigen::Vector3d& t) -> Eigen::Vector3d {
  const double a = (t.x() - 100) / 120;
  const Eigen::Vector3d local(120 * std::sin(a), t.y() - 75, 120 * (1 - std::cos(a)));
  return kRotation * local + kTranslation;
};

TEST(ReconstructObject, AnUndeformedObjectIsItsTemplateEvenWhereUnmatched) {
  const Case c = MakeCase(true, kRigid, kRightPart);
  ReconstructionOptions o;
  const ObjectReconstruction r = Reconstruct(c, o);
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(r.initial_shape, "rigid");
  const double all = Rmse(r.mesh, c.truth, [](const Eigen::Vector2f&) { return true; });
  const double unmatched = Rmse(r.mesh, c.truth, kLeftPart);
  o.rigid_hypothesis = false;
  const ObjectReconstruction a = Reconstruct(c, o);
  ASSERT_TRUE(a.accepted) << a.reason;
  EXPECT_EQ(a.initial_shape, "analytic");
  const double analytic_unmatched = Rmse(a.mesh, c.truth, kLeftPart);
  std::printf(
      "undeformed bump: rigid start %.3f mm (unmatched part %.3f mm), analytic start "
      "%.3f mm on the unmatched part; %d of %zu vertices supported\n",
      all, unmatched, analytic_unmatched, r.supported_vertices, c.templ.NumVertices());
  EXPECT_LT(all, 0.3);
  EXPECT_LT(unmatched, 0.5);
  EXPECT_LT(r.supported_vertices, static_cast<int>(c.templ.NumVertices()) * 3 / 4);
}

TEST(ReconstructObject, APuffedObjectIsRefinedFromItsPosedTemplate) {
  // The bump 15% higher than the template's: the surface stretched, which the isometric model
  // does not allow. The posed template is the only start refined (no analytical one beside
  // it), and it is not worse than what the analytical start alone gives.
  const auto puffed = [](const Eigen::Vector3d& t) -> Eigen::Vector3d {
    return kRigid(Eigen::Vector3d(t.x(), t.y(), 1.15 * t.z()));
  };
  const Case c = MakeCase(true, puffed, [](const Eigen::Vector2f&) { return true; });
  ReconstructionOptions o;
  const ObjectReconstruction r = Reconstruct(c, o);
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(r.initial_shape, "rigid");
  o.rigid_hypothesis = false;
  const ObjectReconstruction a = Reconstruct(c, o);
  ASSERT_TRUE(a.accepted) << a.reason;
  const auto all = [](const Eigen::Vector2f&) { return true; };
  const double from_rigid = Rmse(r.mesh, c.truth, all), from_analytic = Rmse(a.mesh, c.truth, all);
  std::printf("puffed bump: %.3f mm from the posed template, %.3f mm from the analytical start\n",
              from_rigid, from_analytic);
  EXPECT_LT(from_rigid, from_analytic + 0.05);
  EXPECT_LT(from_rigid, 2.0);
}

TEST(ReconstructObject, AReliefFollowsAPuffedBumpAtItsTrueDepth) {
  // The same puffed bump, its footprint kept: the isometric model keeps the template's
  // lengths, so it can only shrink the stretched surface towards the camera; the relief model
  // keeps the footprint, which fixes the depth. Matched everywhere, then right of u = 70 mm
  // only, where the smooth heights carry the bump on.
  const auto puffed = [](const Eigen::Vector3d& t) -> Eigen::Vector3d {
    return kRigid(Eigen::Vector3d(t.x(), t.y(), 1.15 * t.z()));
  };
  const auto all = [](const Eigen::Vector2f&) { return true; };
  const Deformation relief{DeformationKind::kRelief, {}};
  for (const bool partly : {false, true}) {
    const Case c = MakeCase(true, puffed, partly ? kRightPart : all);
    const ObjectReconstruction i = Reconstruct(c, {}), r = Reconstruct(c, {}, relief);
    ASSERT_TRUE(i.accepted) << i.reason;
    ASSERT_TRUE(r.accepted) << r.reason;
    EXPECT_EQ(r.deformation, DeformationKind::kRelief);
    const double e_iso = Rmse(i.mesh, c.truth, all), e_relief = Rmse(r.mesh, c.truth, all);
    std::printf("puffed bump matched %s: isometric %.3f mm, relief %.3f mm (stretch %.4f)\n",
                partly ? "on the right" : "everywhere", e_iso, e_relief, r.refine.isometry_rms);
    EXPECT_LT(e_relief, (partly ? 0.5 : 0.25) * e_iso);
    EXPECT_LT(e_relief, partly ? 1.0 : 0.5);
  }
}

TEST(ReconstructObject, ADeformedSheetIsNotTakenForItsRigidTemplate) {
  // A flat sheet rolled: the rigid template cannot explain it.
  const Case c = MakeCase(false, kRolled, [](const Eigen::Vector2f&) { return true; });
  const ObjectReconstruction r = Reconstruct(c, {});
  ASSERT_TRUE(r.accepted) << r.reason;
  // The fitted roll replaces the analytical start for an isometric sheet; never the template.
  EXPECT_EQ(r.initial_shape, "rolled");
  EXPECT_GT(r.rigid_reprojection_rms_px, 3 * r.analytic_reprojection_rms_px);
  EXPECT_LT(Rmse(r.mesh, c.truth, [](const Eigen::Vector2f&) { return true; }), 1.0);
}

// R = 55 mm: 208 degrees over the 200 mm side, 0.9 m away; matched where u < 150 mm only.
const auto kRolledFar = [](const Eigen::Vector3d& t) -> Eigen::Vector3d {
  const double a = (t.x() - 100) / 55;
  const Eigen::Vector3d local(55 * std::sin(a), t.y() - 75, 55 * (1 - std::cos(a)));
  return kRotation * local + Eigen::Vector3d(-60, 30, 900);
};
const auto kMatched = [](const Eigen::Vector2f& uv) { return uv.x() < 150; };

TEST(ReconstructObject, ASheetRolledPastHalfATurnStartsFromARolledTemplate) {
  // 100 matches (1 px of noise) on kRolledFar: the analytical solution is far off and the
  // flat template further.
  const auto all = [](const Eigen::Vector2f&) { return true; };
  const Case c = MakeCase(false, kRolledFar, kMatched, 100, 1.0);
  ReconstructionOptions o;
  const ObjectReconstruction r = Reconstruct(c, o);
  ASSERT_TRUE(r.accepted) << r.reason;
  o.rolled_start = false;
  const ObjectReconstruction without = Reconstruct(c, o);
  ASSERT_TRUE(without.accepted) << without.reason;
  std::printf(
      "sheet rolled 208 degrees, matched over 3/4: from the %s start (rolled %.0f deg) RMSE "
      "%.2f mm (matched part %.2f); without the rolled start, from the %s start, %.2f mm "
      "(%.2f)\n",
      r.initial_shape.c_str(), r.rolled.bend_deg, Rmse(r.mesh, c.truth, all),
      Rmse(r.mesh, c.truth, kMatched), without.initial_shape.c_str(),
      Rmse(without.mesh, c.truth, all), Rmse(without.mesh, c.truth, kMatched));
  EXPECT_EQ(r.initial_shape, "rolled");
  EXPECT_GE(r.rolled.reprojection_rms_px, 0);
  EXPECT_LT(Rmse(r.mesh, c.truth, all), 0.7 * Rmse(without.mesh, c.truth, all));
  EXPECT_LT(Rmse(r.mesh, c.truth, kMatched), 0.8 * Rmse(without.mesh, c.truth, kMatched));
  // The roll is fitted (the true 208 degrees, not the grid's 180) for an isometric sheet in a
  // calibrated photo; an extensible one keeps the grid's roll.
  EXPECT_GT(std::abs(r.rolled.bend_deg), 190) << r.rolled.bend_deg;
  o.rolled_start = true;
  const ObjectReconstruction extensible =
      Reconstruct(c, o, Deformation{DeformationKind::kExtensible, 50.0});
  ASSERT_TRUE(extensible.accepted) << extensible.reason;
  const std::vector<double> grid = RollSearchOptions().bends_deg;
  EXPECT_NE(std::find(grid.begin(), grid.end(), std::abs(std::round(extensible.rolled.bend_deg))),
            grid.end())
      << extensible.rolled.bend_deg;
}

// A given start (the focal length profile's continuation) is the only one refined: from the
// truth, the sheet rolled past half a turn stays there; from the flat template, posed where
// the truth is, it stays far from explaining the matches (the roll would have been found).
TEST(ReconstructObject, AGivenStartIsTheOnlyOneRefined) {
  const Case c = MakeCase(false, kRolledFar, kMatched, 100, 1.0);
  ReconstructionOptions o;
  const ObjectReconstruction defaults = Reconstruct(c, o);
  o.start_shape = &c.truth;
  const ObjectReconstruction from_truth = Reconstruct(c, o);
  std::vector<Eigen::Vector3d> flat;
  for (const Eigen::Vector3f& v : c.templ.vertices)
    flat.push_back(kRigid(v.cast<double>()) + Eigen::Vector3d(-60, 30, 900) - kTranslation);
  o.start_shape = &flat;
  const ObjectReconstruction from_flat = Reconstruct(c, o);
  ASSERT_TRUE(defaults.accepted && from_truth.accepted) << defaults.reason << from_truth.reason;
  std::printf(
      "given starts: from the truth RMSE %.2f mm on the matched part (%.2f px), from the flat "
      "template %.2f px (%s); default starts (%s) %.2f mm\n",
      Rmse(from_truth.mesh, c.truth, kMatched), from_truth.refine.reprojection_rms_px,
      from_flat.refine.reprojection_rms_px, from_flat.accepted ? "accepted" : "rejected",
      defaults.initial_shape.c_str(), Rmse(defaults.mesh, c.truth, kMatched));
  EXPECT_EQ(from_truth.initial_shape, "given");
  EXPECT_EQ(from_flat.initial_shape, "given");
  EXPECT_LT(Rmse(from_truth.mesh, c.truth, kMatched), 1.0);
  EXPECT_LT(from_truth.refine.reprojection_rms_px, 1.5);  // 1 px of noise
  EXPECT_GT(from_flat.refine.reprojection_rms_px, 5 * from_truth.refine.reprojection_rms_px);
  flat.pop_back();
  try {
    Reconstruct(c, o);
    ADD_FAILURE() << "a start with a vertex missing was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("start_shape"), std::string::npos) << e.what();
  }
}

TEST(ReconstructObject, AConicalSheetIsNotSpoiledByFollowingItsRoll) {
  // A developable sheet that is no cylinder: the template wrapped on a cone (half-angle 30
  // degrees, apex 350 mm below its centre in P: 45-64 degrees of turn, more at the edge
  // nearer the apex), 0.8 m away, matched (150 inliers, 1 px) where u < 130 mm. The unmatched part
  // follows the fitted roll, a generalised cylinder, which a cone is not: what the synthetic
  // sets never show. It does worse there than carrying the border's bend on
  // (--no-roll-continuation), 2.8 against 1.7 mm at d76d323, but stays within about 1% of the
  // diagonal (250 mm).
  const auto cone = [](const Eigen::Vector3d& t) -> Eigen::Vector3d {
    // Generator length r from the apex and angle theta in P; on the cone, the circle of
    // radius r sin(a) at r cos(a) along the axis, at azimuth theta / sin(a).
    const Eigen::Vector2d apex(100, -350);
    const Eigen::Vector2d d(t.x() - apex.x(), t.y() - apex.y());
    const double r = d.norm(), theta = std::atan2(d.x(), d.y()), sin_a = 0.5;
    const double cos_a = std::sqrt(1 - sin_a * sin_a), phi = theta / sin_a, rho = r * sin_a;
    const Eigen::Vector3d local(rho * std::sin(phi), r * cos_a - 425 * cos_a,
                                rho * std::cos(phi) - 425 * sin_a);
    return kRotation * local + Eigen::Vector3d(-40, 20, 800);
  };
  const auto matched = [](const Eigen::Vector2f& uv) { return uv.x() < 130; };
  const auto unmatched = [](const Eigen::Vector2f& uv) { return uv.x() >= 130; };
  const Case c = MakeCase(false, cone, matched, 150, 1.0);
  // Isometric by construction: the truth keeps the template's edges (to chords).
  EXPECT_LT(IsometryRms(c.templ, c.truth), 2e-3);
  ReconstructionOptions o;
  const ObjectReconstruction r = Reconstruct(c, o);
  o.roll_continuation = false;
  const ObjectReconstruction bend = Reconstruct(c, o);
  ASSERT_TRUE(r.accepted) << r.reason;
  ASSERT_TRUE(bend.accepted) << bend.reason;
  std::printf(
      "conical sheet, matched where u < 130 mm: from the %s start (rolled %.0f deg); unmatched "
      "part RMSE %.2f mm following the roll, %.2f mm carrying the bend on (matched part %.2f / "
      "%.2f)\n",
      r.initial_shape.c_str(), r.rolled.bend_deg, Rmse(r.mesh, c.truth, unmatched),
      Rmse(bend.mesh, c.truth, unmatched), Rmse(r.mesh, c.truth, matched),
      Rmse(bend.mesh, c.truth, matched));
  EXPECT_LT(Rmse(r.mesh, c.truth, unmatched), 2.0 * Rmse(bend.mesh, c.truth, unmatched));
  EXPECT_LT(Rmse(r.mesh, c.truth, unmatched), 3.5);
  EXPECT_LT(Rmse(r.mesh, c.truth, matched), 1.2 * Rmse(bend.mesh, c.truth, matched));
}

// A model of one figure: confidence = sigmoid(2 (hull fraction - 0.5) / 0.25).
ConfidenceModel HullModel() {
  return ConfidenceModel::FromJson({{"features", {"inlier_hull_fraction"}},
                                    {"mean", {0.5}},
                                    {"scale", {0.25}},
                                    {"weights", {2.0}},
                                    {"bias", 0.0},
                                    {"doubtful_below", 0.5},
                                    {"vertex_distance_scale", 5.0}},
                                   "test model");
}

TEST(AlignObjectTexture, GivesWhatReconstructObjectGivesWithThePhotometricStage) {
  // The photometric stage run later, from the shape ReconstructObject kept, must be the one
  // ReconstructObject runs itself: same mesh, figures and confidence. (A texture of smoothed
  // noise and a photo of it warped at random: the equivalence, not the alignment, is tested.)
  const Case c = MakeCase(false, kRolled, kRightPart, 120);
  cv::Mat texture(300, 400, CV_8U), photo(720, 1280, CV_8U);
  cv::randu(texture, 0, 255);
  cv::GaussianBlur(texture, texture, cv::Size(), 3);
  cv::randu(photo, 0, 255);
  cv::GaussianBlur(photo, photo, cv::Size(), 3);
  const PhotometricImage image(photo, 1.5);
  ObjectPhotometry photometry;
  photometry.photo = &image;
  photometry.texture = texture;
  photometry.px_per_mm = 2;
  ReconstructionOptions o;
  o.photometric.enabled = true;
  const ObjectReconstruction at_once =
      ReconstructObject(c.templ, c.face_metric, c.features, c.warp, c.camera, o, {}, &photometry);
  ObjectReconstruction later = Reconstruct(c, o);
  ASSERT_TRUE(at_once.photometric.applied);
  EXPECT_FALSE(later.photometric.applied);
  ASSERT_EQ(later.shape_before_texture.size(), c.templ.NumVertices());
  AlignObjectTexture(c.templ, c.face_metric, c.features, c.warp, c.camera, o, {}, photometry,
                     &later);
  EXPECT_EQ(later.accepted, at_once.accepted);
  EXPECT_TRUE(later.photometric.applied);
  EXPECT_EQ(later.photometric.visible, at_once.photometric.visible);
  EXPECT_EQ(later.photometric.iterations, at_once.photometric.iterations);
  ASSERT_EQ(later.mesh.vertices.size(), at_once.mesh.vertices.size());
  for (size_t i = 0; i < later.mesh.vertices.size(); ++i)
    ASSERT_EQ(later.mesh.vertices[i], at_once.mesh.vertices[i]) << i;
  EXPECT_EQ(later.mesh.quality, at_once.mesh.quality);
  EXPECT_EQ(later.refine.reprojection_rms_px, at_once.refine.reprojection_rms_px);
  EXPECT_EQ(later.confidence.confidence, at_once.confidence.confidence);
}

TEST(Confidence, FiguresSayWhatTheMatchesCover) {
  const Case all = MakeCase(false, kRolled, [](const Eigen::Vector2f&) { return true; });
  const Case right = MakeCase(false, kRolled, kRightPart);
  const ConfidenceModel model = HullModel();
  ReconstructionOptions o;
  o.confidence_model = &model;
  const ObjectReconstruction a = Reconstruct(all, o);
  const ObjectReconstruction r = Reconstruct(right, o);
  ASSERT_TRUE(a.accepted && r.accepted) << a.reason << r.reason;
  const ConfidenceFigures& fa = a.confidence_figures;
  const ConfidenceFigures& fr = r.confidence_figures;
  ASSERT_EQ(fa.values.size(), ConfidenceFigureNames().size());
  // 800 inliers over the whole 200 x 150 mm sheet span nearly all of it; right of u = 70 mm,
  // 130/200 of it. The left edge is then 70 mm from every inlier: 28% of the 250 mm diagonal.
  EXPECT_GT(fa.Get("inlier_hull_fraction"), 0.95);
  EXPECT_NEAR(fr.Get("inlier_hull_fraction"), 0.65, 0.03);
  EXPECT_NEAR(fr.Get("max_support_distance"), 28, 1);
  EXPECT_LT(fa.Get("max_support_distance"), 6);  // a corner: 10 mm from the nearest of 800
  EXPECT_NEAR(fa.Get("log_inliers"), std::log(801.0), 1e-9);
  // The roll turns 95 degrees: far from the template posed rigidly.
  EXPECT_GT(fa.Get("bend"), 2);
  EXPECT_EQ(fa.Get("refine_converged"), a.refine.converged ? 1.0 : 0.0);
  EXPECT_THROW(fa.Get("no such figure"), Error);
  // The model: sigmoid(2 (h - 0.5) / 0.25); the partial view is doubtful at 0.5.
  EXPECT_NEAR(a.confidence.confidence,
              1 / (1 + std::exp(-8 * (fa.Get("inlier_hull_fraction") - 0.5))), 1e-12);
  EXPECT_FALSE(a.confidence.doubtful);
  EXPECT_LT(r.confidence.confidence, a.confidence.confidence);
  // Per vertex: the object's confidence where matched, falling with the distance to them.
  ASSERT_EQ(r.mesh.quality.size(), r.mesh.NumVertices());
  double left = 0, matched = 0;
  int n_left = 0, n_matched = 0;
  for (size_t i = 0; i < r.mesh.NumVertices(); ++i) {
    EXPECT_GE(r.mesh.quality[i], 0);
    EXPECT_LE(r.mesh.quality[i], r.confidence.confidence + 1e-6);
    if (r.mesh.uv[i].x() < 30) left += r.mesh.quality[i], ++n_left;
    if (r.mesh.uv[i].x() > 100) matched += r.mesh.quality[i], ++n_matched;
  }
  EXPECT_LT(left / n_left, 0.2 * matched / n_matched);
}

TEST(Confidence, ModelFilesAreValidated) {
  Json good = HullModel().ToJson();
  EXPECT_NO_THROW(ConfidenceModel::FromJson(good, "m.json"));
  const auto refused = [&](const std::function<void(Json&)>& change, const std::string& field) {
    Json j = good;
    change(j);
    try {
      ConfidenceModel::FromJson(j, "m.json");
      ADD_FAILURE() << "accepted a model with a bad " << field;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("m.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  refused([](Json& j) { j["features"] = {"colour_of_the_sky"}; }, "features[0]");
  refused([](Json& j) { j["weights"] = {1.0, 2.0}; }, "weights");
  refused([](Json& j) { j["scale"] = {0.0}; }, "scale[0]");
  refused([](Json& j) { j["doubtful_below"] = 1.5; }, "doubtful_below");
  refused([](Json& j) { j.erase("bias"); }, "bias");
  // The embedded one parses and names only figures reconstruct computes.
  EXPECT_NO_THROW(ConfidenceModel::Calibrated());
  EXPECT_FALSE(ConfidenceModel::Calibrated().features.empty());
}

TEST(PhotoReconstructionOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  using O = PhotoReconstructionOptions;
  ExpectRefused<O>("focal_samples", [](O& o) { o.focal_samples = 2; });
  ExpectRefused<O>("focal_profile_steps", [](O& o) { o.focal_profile_steps = -1; });
  ExpectRefused<O>("max_focal_spread", [](O& o) { o.max_focal_spread = 0.5; });
  ExpectRefused<O>("max_iterations",
                   [](O& o) { o.reconstruction.refine_options.max_iterations = 0; });
}

TEST(ReconstructionOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  using O = ReconstructionOptions;
  ExpectRefused<O>("uncalibrated_isometry_weight",
                   [](O& o) { o.uncalibrated_isometry_weight = -1; });
  ExpectRefused<O>("slow_function_tolerance", [](O& o) { o.slow_function_tolerance = 0; });
  ExpectRefused<O>("support_radius_mm", [](O& o) { o.support_radius_mm = std::nan(""); });
  ExpectRefused<O>("support_matches", [](O& o) { o.support_matches = 0; });
  ExpectRefused<O>("rigid_max_rms_ratio", [](O& o) { o.rigid_max_rms_ratio = -1; });
  ExpectRefused<O>("min_valid_fraction", [](O& o) { o.min_valid_fraction = 1.5; });
  ExpectRefused<O>("max_reprojection_rms_px", [](O& o) { o.max_reprojection_rms_px = 0; });
  ExpectRefused<O>("max_iterations", [](O& o) { o.refine_options.max_iterations = 0; });
  ExpectRefused<O>("directions", [](O& o) { o.roll_search.directions = 0; });
  ExpectRefused<O>("analytic_max_rms_ratio", [](O& o) { o.analytic_max_rms_ratio = 0.5; });
  ExpectRefused<PhotoReconstructionOptions>("support_matches", [](PhotoReconstructionOptions& o) {
    o.reconstruction.support_matches = 0;
  });
  // A negative radius is valid: the warp everywhere.
  O everywhere;
  everywhere.support_radius_mm = -1;
  EXPECT_NO_THROW(everywhere.Check());
  // The library entry refuses them too, before any work.
  const Case c = MakeCase(true, kRigid, kRightPart);
  O bad;
  bad.support_matches = 0;
  EXPECT_THROW(Reconstruct(c, bad), Error);
}

}  // namespace
}  // namespace defrecon
