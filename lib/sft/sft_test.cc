#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <random>

#include "option_checks.h"
#include "sft/continuation.h"
#include "sft/isometric_sft.h"
#include "sft/projection_residual.h"
#include "sft/refinement.h"
#include "sft/rolled_start.h"

namespace defrecon {
namespace {

// A surface phi: P -> camera frame with its exact Jacobian.
struct Surface {
  std::function<Eigen::Vector3d(const Eigen::Vector2d&)> point;
  std::function<Eigen::Matrix<double, 3, 2>(const Eigen::Vector2d&)> jacobian;
};

WarpSample ExactWarp(const Surface& s, const Eigen::Vector2d& p) {
  const Eigen::Vector3d X = s.point(p);
  const Eigen::Matrix<double, 3, 2> D = s.jacobian(p);
  WarpSample w;
  w.eta = X.head<2>() / X.z();
  Eigen::Matrix<double, 2, 3> dproj;
  dproj << 1 / X.z(), 0, -X.x() / (X.z() * X.z()), 0, 1 / X.z(), -X.y() / (X.z() * X.z());
  w.jacobian = dproj * D;
  return w;
}

const Eigen::Matrix3d kRotation =
    (Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, 0.1).normalized())).toRotationMatrix();
const Eigen::Vector3d kTranslation(-40, 25, 480);

// A 200 x 150 mm sheet rolled about an axis along v (radius R), then posed: an isometry.
Surface Cylinder(double radius) {
  Surface s;
  s.point = [radius](const Eigen::Vector2d& p) {
    const double a = (p.x() - 100) / radius;
    const Eigen::Vector3d local(radius * std::sin(a), p.y() - 75, radius * (1 - std::cos(a)));
    return Eigen::Vector3d(kRotation * local + kTranslation);
  };
  s.jacobian = [radius](const Eigen::Vector2d& p) {
    const double a = (p.x() - 100) / radius;
    Eigen::Matrix<double, 3, 2> local;
    local << std::cos(a), 0, 0, 1, std::sin(a), 0;
    return Eigen::Matrix<double, 3, 2>(kRotation * local);
  };
  return s;
}

TEST(IsometricSft, PointwiseDepthOfACylinderIsExact) {
  const Surface s = Cylinder(120);
  for (double u : {5.0, 60.0, 100.0, 170.0}) {
    for (double v : {3.0, 75.0, 140.0}) {
      const Eigen::Vector2d p(u, v);
      const IsometricPoint q = SolveIsometricPoint(ExactWarp(s, p), Eigen::Matrix2d::Identity());
      ASSERT_TRUE(q.valid);
      EXPECT_NEAR((q.point - s.point(p)).norm(), 0.0, 1e-8) << u << " " << v;
      // One gradient candidate is the true grad(log gamma) = grad(Z) / Z.
      const Eigen::Vector2d truth = s.jacobian(p).row(2).transpose() / s.point(p).z();
      const double best = std::min((q.log_depth_gradients[0] - truth).norm(),
                                   (q.log_depth_gradients[1] - truth).norm());
      EXPECT_NEAR(best, 0.0, 1e-10);
    }
  }
}

TEST(IsometricSft, ShapeOfACylinderIsExactAtEveryVertex) {
  const Surface s = Cylinder(90);
  const TriMesh mesh = MakeGridMesh(200, 150, 10);
  const auto warp = [&](const Eigen::Vector2d& p) { return ExactWarp(s, p); };
  const AnalyticShape pointwise = SolveIsometricShape(mesh, VertexMetrics(mesh, {}), warp, false);
  const AnalyticShape integrated = SolveIsometricShape(mesh, VertexMetrics(mesh, {}), warp, true);
  EXPECT_EQ(pointwise.num_valid, static_cast<int>(mesh.NumVertices()));
  double worst = 0, worst_integrated = 0;
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    const Eigen::Vector3d truth = s.point(mesh.uv[i].cast<double>());
    worst = std::max(worst, (pointwise.vertices[i] - truth).norm());
    worst_integrated = std::max(worst_integrated, (integrated.vertices[i] - truth).norm());
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(worst_integrated, 0.1);  // trapezoidal integration over 10 mm edges
}

// A few vertices whose warp is badly wrong (as where a warp extrapolates past its matches):
// dropping them and reweighting the integration keep the rest of the surface, where a plain
// least-squares integration spreads their error (measured: 27 mm elsewhere, now 0.1 mm).
TEST(IsometricSft, FewCorruptVerticesDoNotSpoilTheIntegratedShape) {
  const Surface s = Cylinder(90);
  const TriMesh mesh = MakeGridMesh(200, 150, 10);
  std::vector<char> corrupt(mesh.NumVertices(), 0);
  for (size_t i = 0; i < mesh.NumVertices(); i += 23) corrupt[i] = 1;  // about 4%
  const auto warp = [&](const Eigen::Vector2d& p) {
    WarpSample w = ExactWarp(s, p);
    for (size_t i = 0; i < mesh.NumVertices(); ++i)
      if (corrupt[i] && (mesh.uv[i].cast<double>() - p).norm() < 1e-9) w.jacobian *= 0.5;
    return w;  // half the Jacobian: the pointwise depth doubles there
  };
  const AnalyticShape shape = SolveIsometricShape(mesh, VertexMetrics(mesh, {}), warp, true);
  double worst = 0;
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    if (!corrupt[i])
      worst = std::max(worst, (shape.vertices[i] - s.point(mesh.uv[i].cast<double>())).norm());
  std::printf("corrupt vertices: worst error elsewhere %.3f mm\n", worst);
  EXPECT_LT(worst, 2.0) << "mm, at about 600 mm";
}

// A curved template: T(u, v) = (u, v, h(u, v)) over a 160 x 160 mm patch, G = I + grad h grad h^T,
// moved rigidly (an isometry of T). The pointwise solution needs G: with G = I it is wrong.
TEST(IsometricSft, NonPlanarTemplateWithMetric) {
  auto h = [](const Eigen::Vector2d& p) {
    return 35.0 * std::exp(-((p.x() - 80) * (p.x() - 80) + (p.y() - 80) * (p.y() - 80)) / 3000.0);
  };
  auto grad_h = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(-2 * (p.x() - 80) / 3000.0 * h(p), -2 * (p.y() - 80) / 3000.0 * h(p));
  };
  Surface s;
  s.point = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector3d(kRotation * Eigen::Vector3d(p.x() - 80, p.y() - 80, h(p)) +
                           kTranslation);
  };
  s.jacobian = [&](const Eigen::Vector2d& p) {
    Eigen::Matrix<double, 3, 2> local;
    const Eigen::Vector2d g = grad_h(p);
    local << 1, 0, 0, 1, g.x(), g.y();
    return Eigen::Matrix<double, 3, 2>(kRotation * local);
  };
  double worst_with_metric = 0, worst_identity = 0;
  for (double u = 10; u < 160; u += 25) {
    for (double v = 10; v < 160; v += 25) {
      const Eigen::Vector2d p(u, v);
      const Eigen::Vector2d g = grad_h(p);
      const Eigen::Matrix2d G = Eigen::Matrix2d::Identity() + g * g.transpose();
      const IsometricPoint q = SolveIsometricPoint(ExactWarp(s, p), G);
      ASSERT_TRUE(q.valid);
      worst_with_metric = std::max(worst_with_metric, (q.point - s.point(p)).norm());
      const IsometricPoint wrong =
          SolveIsometricPoint(ExactWarp(s, p), Eigen::Matrix2d::Identity());
      worst_identity = std::max(worst_identity, (wrong.point - s.point(p)).norm());
    }
  }
  EXPECT_LT(worst_with_metric, 1e-8);
  EXPECT_GT(worst_identity, 1.0);  // mm: the metric matters

  // The per-face metric of a mesh sampled from T approximates G.
  TriMesh mesh = MakeGridMesh(160, 160, 4);
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    const Eigen::Vector2d p = mesh.uv[i].cast<double>();
    mesh.vertices[i] = Eigen::Vector3f(p.x(), p.y(), h(p));
  }
  const auto faces = FaceMetrics(mesh);
  const auto vertex = VertexMetrics(mesh, faces);
  const Eigen::Vector2d p(100, 60);
  const Eigen::Vector2d g = grad_h(p);
  const Eigen::Matrix2d G = Eigen::Matrix2d::Identity() + g * g.transpose();
  size_t nearest = 0;
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    if ((mesh.uv[i].cast<double>() - p).norm() < (mesh.uv[nearest].cast<double>() - p).norm())
      nearest = i;
  EXPECT_LT((vertex[nearest] - G).norm(), 0.01);
}

struct Scene {
  TriMesh mesh;  // template (flat sheet)
  std::vector<Eigen::Vector3d> truth;
  std::vector<MeshObservation> observations;
  Eigen::Matrix3d K;
};

Scene CylinderScene(double noise_px, unsigned seed) {
  Scene sc;
  const Surface s = Cylinder(110);
  sc.mesh = MakeGridMesh(200, 150, 10);
  for (const auto& uv : sc.mesh.uv) sc.truth.push_back(s.point(uv.cast<double>()));
  sc.K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> face(0, static_cast<int>(sc.mesh.NumFaces()) - 1);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> noise(0, noise_px);
  for (int k = 0; k < 1500; ++k) {
    MeshObservation o;
    o.face = face(rng);
    double a = unit(rng), b = unit(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    o.barycentric = {1 - a - b, a, b};
    const auto& f = sc.mesh.faces[o.face];
    const Eigen::Vector3d X = o.barycentric[0] * sc.truth[f[0]] +
                              o.barycentric[1] * sc.truth[f[1]] + o.barycentric[2] * sc.truth[f[2]];
    const Eigen::Vector3d x = sc.K * X;
    o.pixel = x.head<2>() / x.z() + Eigen::Vector2d(noise(rng), noise(rng));
    sc.observations.push_back(o);
  }
  return sc;
}

// The refinement's hand-made Jacobians against automatic differentiation of the same
// residuals written independently (ProjectionResidual, the edge's relative strain), at random
// points, one of them behind the camera (clamped to just in front: no depth derivative).
struct AutoReprojection {
  Eigen::Vector3d b;
  Eigen::Vector2d pixel;
  Eigen::Matrix3d K;
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, const T* scale, T* r) const {
    T p[3];
    for (int c = 0; c < 3; ++c) p[c] = b[0] * x0[c] + b[1] * x1[c] + b[2] * x2[c];
    ProjectionResidual(K, pixel, scale, p, r);
    return true;
  }
};
struct AutoEdgeStrain {
  double length, weight;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    T d2 = T(1e-12);
    for (int c = 0; c < 3; ++c) d2 += (a[c] - b[c]) * (a[c] - b[c]);
    r[0] = weight * (sqrt(d2) - length) / length;
    return true;
  }
};

// Residuals and Jacobians of `cost` and `reference` at `blocks` agree to `tolerance`.
void ExpectSameDerivatives(const ceres::CostFunction& cost, const ceres::CostFunction& reference,
                           std::vector<std::vector<double>> blocks, double tolerance) {
  const int m = cost.num_residuals();
  ASSERT_EQ(m, reference.num_residuals());
  std::vector<const double*> x;
  for (const auto& b : blocks) x.push_back(b.data());
  std::vector<double> r(m), r_ref(m);
  std::vector<std::vector<double>> j(blocks.size()), j_ref(blocks.size());
  std::vector<double*> jp, jp_ref;
  for (size_t k = 0; k < blocks.size(); ++k) {
    j[k].assign(m * blocks[k].size(), 0);
    j_ref[k].assign(m * blocks[k].size(), 1);
    jp.push_back(j[k].data());
    jp_ref.push_back(j_ref[k].data());
  }
  ASSERT_TRUE(cost.Evaluate(x.data(), r.data(), jp.data()));
  ASSERT_TRUE(reference.Evaluate(x.data(), r_ref.data(), jp_ref.data()));
  for (int i = 0; i < m; ++i) EXPECT_NEAR(r[i], r_ref[i], tolerance * (1 + std::abs(r_ref[i])));
  for (size_t k = 0; k < blocks.size(); ++k)
    for (size_t i = 0; i < j[k].size(); ++i)
      EXPECT_NEAR(j[k][i], j_ref[k][i], tolerance * (1 + std::abs(j_ref[k][i])))
          << "block " << k << " entry " << i;
}

TEST(Refinement, HandMadeJacobiansMatchAutomaticDifferentiation) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix3d K;
  K << 1100, 3, 640, 0, 1050, 360, 0, 0, 1;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::vector<double>> blocks;
    for (int k = 0; k < 3; ++k)
      blocks.push_back({100 * u(rng), 100 * u(rng), trial == 0 ? -50.0 : 600 + 200 * u(rng)});
    blocks.push_back({1 + 0.3 * u(rng)});
    Eigen::Vector3d b(0.2 + 0.1 * u(rng), 0.3 + 0.1 * u(rng), 0);
    b[2] = 1 - b[0] - b[1];
    const Eigen::Vector2d pixel(640 + 300 * u(rng), 360 + 200 * u(rng));
    const std::unique_ptr<ceres::CostFunction> cost(NewReprojectionCost(b, pixel, K));
    ceres::AutoDiffCostFunction<AutoReprojection, 2, 3, 3, 3, 1> reference(
        new AutoReprojection{b, pixel, K});
    ExpectSameDerivatives(*cost, reference, blocks, 1e-9);

    const double length = 5 + 10 * (1 + u(rng)), weight = 1000 * (1 + u(rng));
    const std::unique_ptr<ceres::CostFunction> edge(NewEdgeLengthCost(length, weight));
    ceres::AutoDiffCostFunction<AutoEdgeStrain, 1, 3, 3> edge_reference(
        new AutoEdgeStrain{length, weight});
    ExpectSameDerivatives(*edge, edge_reference, {blocks[0], blocks[1]}, 1e-9);
  }
}

// The depth-scaled form of a term: the camera-frame point (y0, y1, s y2) into the term,
// differentiated automatically; its reprojection does not depend on s.
struct AutoDepthScaledReprojection {
  AutoReprojection inner;
  template <typename T>
  bool operator()(const T* y0, const T* y1, const T* y2, const T* s, T* r) const {
    const T* y[3] = {y0, y1, y2};
    T x[3][3];
    for (int k = 0; k < 3; ++k) x[k][0] = y[k][0], x[k][1] = y[k][1], x[k][2] = s[0] * y[k][2];
    return inner(x[0], x[1], x[2], s, r);
  }
};
struct AutoDepthScaledEdge {
  AutoEdgeStrain inner;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* s, T* r) const {
    const T x[2][3] = {{a[0], a[1], s[0] * a[2]}, {b[0], b[1], s[0] * b[2]}};
    return inner(x[0], x[1], r);
  }
};

TEST(Refinement, DepthScaledTermsMatchAutomaticDifferentiation) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix3d K;
  K << 1100, 3, 640, 0, 1050, 360, 0, 0, 1;
  using B = TermBlock;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::vector<double>> blocks;
    for (int k = 0; k < 3; ++k) blocks.push_back({100 * u(rng), 100 * u(rng), 600 + 200 * u(rng)});
    blocks.push_back({1 + 0.3 * u(rng)});
    Eigen::Vector3d b(0.2 + 0.1 * u(rng), 0.3 + 0.1 * u(rng), 0);
    b[2] = 1 - b[0] - b[1];
    const Eigen::Vector2d pixel(640 + 300 * u(rng), 360 + 200 * u(rng));
    const std::unique_ptr<ceres::CostFunction> cost(NewDepthScaledCost(
        NewReprojectionCost(b, pixel, K), {B::kVertex, B::kVertex, B::kVertex, B::kFocal}));
    ceres::AutoDiffCostFunction<AutoDepthScaledReprojection, 2, 3, 3, 3, 1> reference(
        new AutoDepthScaledReprojection{{b, pixel, K}});
    ExpectSameDerivatives(*cost, reference, blocks, 1e-9);

    // A term without the focal scale has it appended.
    const double length = 5 + 10 * (1 + u(rng)), weight = 1000 * (1 + u(rng));
    const std::unique_ptr<ceres::CostFunction> edge(
        NewDepthScaledCost(NewEdgeLengthCost(length, weight), {B::kVertex, B::kVertex}));
    ASSERT_EQ(edge->parameter_block_sizes(), (std::vector<int32_t>{3, 3, 1}));
    ceres::AutoDiffCostFunction<AutoDepthScaledEdge, 1, 3, 3, 1> edge_reference(
        new AutoDepthScaledEdge{{length, weight}});
    ExpectSameDerivatives(*edge, edge_reference, {blocks[0], blocks[1], blocks[3]}, 1e-9);
  }
}

TEST(Refinement, DoesNotWorsenAnExactSolution) {
  const Scene sc = CylinderScene(0.0, 1);
  RefineReport report;
  const auto refined =
      RefineShape(sc.mesh, sc.truth, sc.observations, sc.K, RefineOptions(), &report);
  EXPECT_LT(report.initial_reprojection_rms_px, 1e-9);
  // The bending prior pulls a rolled sheet slightly flat; that bias must stay negligible.
  EXPECT_LT(RmsDistance(refined, sc.truth), 0.05);
  EXPECT_LT(report.reprojection_rms_px, 0.05);
}

TEST(Refinement, OptionsOutOfRangeAreRefused) {
  using testing::ExpectRefused;
  ExpectRefused<RefineOptions>("huber_px", [](RefineOptions& o) { o.huber_px = 0; });
  ExpectRefused<RefineOptions>("isometry_weight", [](RefineOptions& o) { o.isometry_weight = -1; });
  ExpectRefused<RefineOptions>("bending_weight", [](RefineOptions& o) { o.bending_weight = -1; });
  ExpectRefused<RefineOptions>("max_iterations", [](RefineOptions& o) { o.max_iterations = 0; });
  ExpectRefused<RefineOptions>("function_tolerance",
                               [](RefineOptions& o) { o.function_tolerance = 0; });
  ExpectRefused<RefineOptions>("focal_prior_weight",
                               [](RefineOptions& o) { o.focal_prior_weight = -1; });
  const Scene sc = CylinderScene(0.0, 1);
  RefineOptions bad;
  bad.max_iterations = 0;
  RefineReport report;
  EXPECT_THROW(RefineShape(sc.mesh, sc.truth, sc.observations, sc.K, bad, &report), Error);
}

TEST(Refinement, RecoversFromAPerturbedStart) {
  const Scene sc = CylinderScene(1.0, 2);
  std::vector<Eigen::Vector3d> start = sc.truth;
  // Depth errors as the analytical solution makes them: smooth, with a global scale error.
  for (size_t i = 0; i < start.size(); ++i)
    start[i] *=
        1.04 + 0.01 * std::sin(sc.mesh.uv[i].x() / 30.0) * std::cos(sc.mesh.uv[i].y() / 40.0);
  RefineReport report;
  const auto refined = RefineShape(sc.mesh, start, sc.observations, sc.K, RefineOptions(), &report);
  const double before = RmsDistance(start, sc.truth), after = RmsDistance(refined, sc.truth);
  std::printf(
      "refinement: RMSE %.2f mm -> %.3f mm, reprojection %.2f -> %.2f px, %d iterations, "
      "%.1f ms\n",
      before, after, report.initial_reprojection_rms_px, report.reprojection_rms_px,
      report.iterations, report.time_ms);
  // Depth along the rays is weakly observed under perspective: the residual error is the
  // part of the 4% scale error the 1 px noise cannot resolve.
  EXPECT_LT(after, 1.5);
  EXPECT_LT(after, before / 10);
  // sigma = 1 px per axis: the RMS of a pure-noise residual vector is sqrt(2) px.
  EXPECT_LT(report.reprojection_rms_px, 1.45);
  EXPECT_LT(report.isometry_rms, 0.01);
}

// A photo without calibration, its focal length guessed 10% short, and a start that explains
// the photo with it (the true shape moved along its rays: depth times 0.9). The refinement
// with the focal length free finds it, near (the sheet at 480 mm, f 1000 px) and far (at
// `distance` times that depth and focal length: a near-affine view), in 6 iterations (at
// ab4e66d, in camera coordinates, the far one took 9).
TEST(Refinement, FindsTheFocalLengthFromAStartThatExplainsTheWrongOne) {
  for (const double distance : {1.0, 4.0}) {
    Scene sc = CylinderScene(0.0, 3);
    sc.K.topRows<2>().leftCols<2>() *= distance;
    for (auto& v : sc.truth) v.z() += (distance - 1) * 480;
    for (auto& o : sc.observations) {
      const Eigen::Vector3d x = sc.K * PointOn(sc.mesh, sc.truth, o);
      o.pixel = x.head<2>() / x.z();
    }
    const double guess = 0.9;
    Eigen::Matrix3d K = sc.K;
    K.topRows<2>().leftCols<2>() *= guess;
    std::vector<Eigen::Vector3d> start = sc.truth;
    for (auto& v : start) v.z() *= guess;
    RefineOptions options;
    options.refine_focal = true;
    options.isometry_weight = 100;  // ReconstructionOptions::uncalibrated_isometry_weight
    options.function_tolerance = 1e-4;
    RefineReport report;
    const auto refined = RefineShape(sc.mesh, start, sc.observations, K, options, &report);
    const double error = guess * report.focal_scale - 1;
    std::printf(
        "at %.0fx the distance: focal error %+.2f%% from %+.1f%%, RMSE %.1f -> %.2f mm, "
        "%d iterations\n",
        distance, 100 * error, 100 * (guess - 1), RmsDistance(start, sc.truth),
        RmsDistance(refined, sc.truth), report.iterations);
    EXPECT_LT(std::abs(error), 0.005);
    EXPECT_LT(RmsDistance(refined, sc.truth), 0.05 * RmsDistance(start, sc.truth));
    EXPECT_LT(report.reprojection_rms_px, 0.5);
  }
}

TEST(RollTemplate, RollsTheSheetIsometricallyByTheGivenBend) {
  const TriMesh mesh = MakeGridMesh(200, 150, 5);
  constexpr double kPi = 3.14159265358979323846;
  for (double direction_deg : {0.0, 30.0, 90.0}) {
    for (double bend_deg : {0.0, 60.0, -180.0}) {
      const double a = direction_deg * kPi / 180;
      const std::vector<Eigen::Vector3d> x = RollTemplate(mesh, a, bend_deg * kPi / 180);
      // Edges become chords of arcs, short by (k h)^2 / 24: at most 9e-4 here (h = 7 mm
      // across the 150 mm side bent 180 degrees).
      EXPECT_LT(IsometryRms(mesh, x), 1e-3) << direction_deg << " " << bend_deg;
      // Across the bending direction, the chord between its extremes is that of the arc.
      const Eigen::Vector2d d(std::cos(a), std::sin(a));
      size_t low = 0, high = 0;
      for (size_t i = 0; i < mesh.NumVertices(); ++i) {
        const double s = mesh.uv[i].cast<double>().dot(d);
        if (s < mesh.uv[low].cast<double>().dot(d)) low = i;
        if (s > mesh.uv[high].cast<double>().dot(d)) high = i;
      }
      const double s_low = mesh.uv[low].cast<double>().dot(d);
      const double s_high = mesh.uv[high].cast<double>().dot(d);
      ASSERT_GT(s_high, s_low);
      // 2 sin(b / 2) / k for the bend b over the extent L, k = b / L.
      const double extent = s_high - s_low, b = std::abs(bend_deg) * kPi / 180;
      const double chord = b > 0 ? 2 * std::sin(b / 2) * extent / b : extent;
      const double measured =
          ((x[high] - x[low]) - (x[high] - x[low]).dot(Eigen::Vector3d(-d.y(), d.x(), 0)) *
                                    Eigen::Vector3d(-d.y(), d.x(), 0))
              .norm();
      EXPECT_NEAR(measured, chord, 1e-6 * extent) << direction_deg << " " << bend_deg;
      if (bend_deg == 0) {
        for (const Eigen::Vector3d& v : x) EXPECT_EQ(v.z(), 0.0);
      }
    }
  }
}

TEST(PoseRolledTemplate, FindsTheCylinderOfAStronglyBentSheet) {
  // R = 60 mm over 200 mm: a bend of 191 degrees, matches on 70% of it. Neither the flat
  // template nor any other roll reprojects them as well.
  const Surface truth = Cylinder(60);
  const TriMesh mesh = MakeGridMesh(200, 150, 10);
  Eigen::Matrix3d K;
  K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  std::vector<Eigen::Vector3d> true_vertices;
  for (const auto& uv : mesh.uv) true_vertices.push_back(truth.point(uv.cast<double>()));
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.5);
  std::vector<MeshObservation> observations;
  for (size_t f = 0; f < mesh.NumFaces(); ++f) {
    const Eigen::Vector3d b(1 / 3.0, 1 / 3.0, 1 / 3.0);
    MeshObservation o{static_cast<int>(f), b, {}};
    const Eigen::Vector3d X = PointOn(mesh, true_vertices, o);
    if (mesh.uv[mesh.faces[f][0]].x() > 140) continue;
    const Eigen::Vector3d p = K * X;
    o.pixel = p.head<2>() / p.z() + Eigen::Vector2d(noise(rng), noise(rng));
    observations.push_back(o);
  }
  const std::vector<Eigen::Matrix2d> metric;
  const SftInput input{mesh, metric, nullptr, observations, K};
  const RolledPose rolled = PoseRolledTemplate(input);
  ASSERT_FALSE(rolled.vertices.empty());
  const double rmse = RmsDistance(rolled.vertices, true_vertices);
  const std::vector<Eigen::Vector3d> flat = PoseTemplate(input);
  std::printf(
      "rolled start of a 191-degree cylinder: direction %.0f deg, bend %.0f deg, reprojection "
      "%.2f px (capped), RMSE %.1f mm over the whole sheet; the flat template posed: %.2f px\n",
      rolled.direction_deg, rolled.bend_deg, rolled.capped_rms_px, rmse,
      flat.empty() ? -1.0 : ReprojectionRms(mesh, flat, observations, K, 8));
  // Bent along u (direction 0 or 180) by about the true 191 degrees: the grid's nearest roll
  // (180 degrees), fitted continuously.
  EXPECT_LT(
      std::min(std::abs(rolled.direction_deg), std::abs(180 - std::abs(rolled.direction_deg))),
      1.0);
  EXPECT_NEAR(std::abs(rolled.bend_deg), 191, 8);
  EXPECT_LT(rmse, 3.0);
  if (!flat.empty()) {
    EXPECT_LT(rolled.capped_rms_px, 0.5 * ReprojectionRms(mesh, flat, observations, K, 8));
  }
  // Deterministic.
  EXPECT_EQ(PoseRolledTemplate(input).vertices, rolled.vertices);
  // Without the fit, the grid's roll itself.
  RollSearchOptions grid_only;
  grid_only.fit_iterations = 0;
  const RolledPose grid = PoseRolledTemplate(input, grid_only);
  ASSERT_FALSE(grid.vertices.empty());
  EXPECT_NEAR(std::abs(grid.bend_deg), 180, 1e-6);
  EXPECT_LT(rolled.capped_rms_px, grid.capped_rms_px);
}

TEST(PoseRolledTemplate, FitsACurvatureThatChangesAlongTheSheet) {
  // k(s) = k0 + k1 s along u from the centre, 126 degrees of turn on one side and 27 on the
  // other, 153 in all (a sheet curling more towards one edge), integrated numerically (the fit
  // integrates by Gauss-Legendre: an independent computation); matches on the first 65% of u only.
  constexpr double kPi = 3.14159265358979323846;
  const double k0 = 0.85 * kPi / 200, k1 = 0.55 * kPi / (100 * 100);
  auto arc = [&](double s) {
    constexpr int kSteps = 4000;
    Eigen::Vector2d p = Eigen::Vector2d::Zero();
    for (int i = 0; i < kSteps; ++i) {
      const double m = s * (i + 0.5) / kSteps, phi = k0 * m + 0.5 * k1 * m * m;
      p += s / kSteps * Eigen::Vector2d(std::cos(phi), std::sin(phi));
    }
    return p;
  };
  const TriMesh mesh = MakeGridMesh(200, 150, 10);
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& uv : mesh.uv) centre += uv.cast<double>() / mesh.NumVertices();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  std::vector<Eigen::Vector3d> true_vertices;
  for (const auto& uv : mesh.uv) {
    const Eigen::Vector2d a = arc(uv.x() - centre.x());
    true_vertices.push_back(R * Eigen::Vector3d(a.x(), uv.y() - centre.y(), a.y()) +
                            Eigen::Vector3d(10, -5, 600));
  }
  Eigen::Matrix3d K;
  K << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 0.5);
  std::vector<MeshObservation> observations;
  for (size_t f = 0; f < mesh.NumFaces(); ++f) {
    if (mesh.uv[mesh.faces[f][0]].x() > 130) continue;
    MeshObservation o{static_cast<int>(f), Eigen::Vector3d(0.2, 0.3, 0.5), {}};
    const Eigen::Vector3d p = K * PointOn(mesh, true_vertices, o);
    o.pixel = p.head<2>() / p.z() + Eigen::Vector2d(noise(rng), noise(rng));
    observations.push_back(o);
  }
  const std::vector<Eigen::Matrix2d> metric;
  const SftInput input{mesh, metric, nullptr, observations, K};
  auto rmse = [&](const std::vector<Eigen::Vector3d>& x) { return RmsDistance(x, true_vertices); };
  const RolledPose fitted = PoseRolledTemplate(input);
  RollSearchOptions grid_only;
  grid_only.fit_iterations = 0;
  const RolledPose grid = PoseRolledTemplate(input, grid_only);
  ASSERT_FALSE(fitted.vertices.empty());
  ASSERT_FALSE(grid.vertices.empty());
  std::printf(
      "a 153-degree sheet curling towards one edge: grid roll %.0f deg, RMSE %.2f mm; fitted "
      "%.0f deg, RMSE %.2f mm, %.2f px\n",
      grid.bend_deg, rmse(grid.vertices), fitted.bend_deg, rmse(fitted.vertices),
      fitted.capped_rms_px);
  EXPECT_NEAR(std::abs(fitted.bend_deg), 153, 8);
  EXPECT_LT(rmse(fitted.vertices), 2.5);
  EXPECT_LT(rmse(fitted.vertices), rmse(grid.vertices) / 5);
  EXPECT_LT(IsometryRms(mesh, fitted.vertices), 1e-3);
}

TEST(RollSearchOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  ExpectRefused<RollSearchOptions>("directions", [](RollSearchOptions& o) { o.directions = 0; });
  ExpectRefused<RollSearchOptions>("bends_deg", [](RollSearchOptions& o) { o.bends_deg = {-5}; });
  ExpectRefused<RollSearchOptions>("sampled_observations",
                                   [](RollSearchOptions& o) { o.sampled_observations = 2; });
  ExpectRefused<RollSearchOptions>("refined_hypotheses",
                                   [](RollSearchOptions& o) { o.refined_hypotheses = 0; });
  ExpectRefused<RollSearchOptions>("fitted_observations",
                                   [](RollSearchOptions& o) { o.fitted_observations = 5; });
  ExpectRefused<RollSearchOptions>("fit_iterations",
                                   [](RollSearchOptions& o) { o.fit_iterations = -1; });
}

// A bump template T (vertices) over a 200 x 150 mm parameterization.
TriMesh BumpTemplate() {
  TriMesh mesh = MakeGridMesh(200, 150, 8);
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    const Eigen::Vector2d p = mesh.uv[i].cast<double>();
    const double h = 30 * std::exp(-(p - Eigen::Vector2d(90, 70)).squaredNorm() / 3000.0);
    mesh.vertices[i] = Eigen::Vector3f(p.x(), p.y(), h);
  }
  return mesh;
}

ContinuationOptions Mode(Continuation mode) {
  ContinuationOptions o;
  o.mode = mode;
  return o;
}

// Mean and worst distance to the truth over the unsupported vertices.
std::pair<double, double> UnsupportedError(const std::vector<Eigen::Vector3d>& out,
                                           const std::vector<Eigen::Vector3d>& truth,
                                           const std::vector<char>& supported) {
  double worst = 0, sum = 0;
  int count = 0;
  for (size_t i = 0; i < out.size(); ++i)
    if (!supported[i]) {
      const double e = (out[i] - truth[i]).norm();
      worst = std::max(worst, e);
      sum += e;
      ++count;
    }
  return {sum / std::max(count, 1), worst};
}

// RMS relative edge-length error over the edges between unsupported vertices.
double UnsupportedStrainRms(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& x,
                            const std::vector<char>& supported) {
  double sum = 0;
  int count = 0;
  for (const auto& [a, b] : MeshEdges(mesh))
    if (!supported[a] && !supported[b]) {
      const double rest = (mesh.vertices[a] - mesh.vertices[b]).cast<double>().norm();
      sum += std::pow(((x[a] - x[b]).norm() - rest) / rest, 2);
      ++count;
    }
  return std::sqrt(sum / std::max(count, 1));
}

TEST(ContinueUnsupported, AnUndeformedTemplateIsRecoveredWhereItHadNoSupport) {
  const TriMesh mesh = BumpTemplate();
  std::vector<Eigen::Vector3d> truth, shape;
  std::vector<char> supported;
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    truth.push_back(kRotation * mesh.vertices[i].cast<double>() + kTranslation);
    supported.push_back(mesh.uv[i].x() > 60);  // the bump's left flank has no matches
    shape.push_back(supported.back() ? truth.back() : Eigen::Vector3d(0, 0, 900));
  }
  for (Continuation mode : {Continuation::kTemplate, Continuation::kBending}) {
    const std::vector<Eigen::Vector3d> out =
        ContinueUnsupported(mesh, shape, supported, Mode(mode));
    for (size_t i = 0; i < out.size(); ++i) {
      if (supported[i]) {
        EXPECT_EQ(out[i], shape[i]);
      }
    }
    EXPECT_LT(UnsupportedError(out, truth, supported).second, 1e-6);
  }
}

TEST(ContinueUnsupported, TheTemplateContinuesABentSheetAlongItsTangent) {
  // Flat template, truth rolled (R = 110 mm): the 30 mm strip without support is continued
  // by the locally fitted plane, off by about d^2 / 2R.
  const Surface s = Cylinder(110);
  const TriMesh mesh = MakeGridMesh(200, 150, 10);
  std::vector<Eigen::Vector3d> truth, shape;
  std::vector<char> supported;
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    truth.push_back(s.point(mesh.uv[i].cast<double>()));
    supported.push_back(mesh.uv[i].x() < 170);
    shape.push_back(supported.back() ? truth.back() : truth.back() + Eigen::Vector3d(0, -60, 0));
  }
  const auto [mean, worst] = UnsupportedError(
      ContinueUnsupported(mesh, shape, supported, Mode(Continuation::kTemplate)), truth, supported);
  std::printf("bent sheet, 30 mm strip continued by the template: mean %.2f mm, worst %.2f mm\n",
              mean, worst);
  // Tangent continuation from the neighbours' centroid (~40 mm back): d^2 / 2R = 7.3 mm.
  EXPECT_LT(mean, 0.5 * 40.0 * 40.0 / 110);
  EXPECT_LT(worst, 15.0);
  EXPECT_GT(worst, 0.5);  // (a plane is not the cylinder)
}

TEST(ContinueUnsupported, BendingCarriesACylinderOnAcrossHalfTheSheet) {
  // R = 70 mm: the unsupported half (u > 100) turns another 82 degrees. The observed half is
  // given with 0.2 mm of noise, as an analytical start would be.
  const Surface s = Cylinder(70);
  const TriMesh mesh = MakeGridMesh(200, 150, 8);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.2);
  std::vector<Eigen::Vector3d> truth, shape;
  std::vector<char> supported;
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    truth.push_back(s.point(mesh.uv[i].cast<double>()));
    supported.push_back(mesh.uv[i].x() < 100);
    shape.push_back(truth.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const auto [template_mean, template_worst] = UnsupportedError(
      ContinueUnsupported(mesh, shape, supported, Mode(Continuation::kTemplate)), truth, supported);
  const std::vector<Eigen::Vector3d> bent =
      ContinueUnsupported(mesh, shape, supported, Mode(Continuation::kBending));
  const auto [mean, worst] = UnsupportedError(bent, truth, supported);
  std::printf(
      "cylinder R 70, half the sheet continued: template mean %.1f mm (worst %.1f), "
      "bending mean %.2f mm (worst %.2f), edge strain RMS there %.4f\n",
      template_mean, template_worst, mean, worst, UnsupportedStrainRms(mesh, bent, supported));
  EXPECT_GT(template_mean, 20.0);  // the plane leaves the sheet far behind
  EXPECT_LT(mean, 0.1 * template_mean);
  EXPECT_LT(worst, 0.1 * template_worst);
  // Lengths kept: the isometric refinement has little to undo.
  EXPECT_LT(UnsupportedStrainRms(mesh, bent, supported), 0.01);
}

// The angle between the far edge's direction along u and the cylinder's tangent at u = 100.
double FarEdgeTurn(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& x) {
  int far = -1, before = -1;
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    if (mesh.uv[i].y() == 0) {
      if (far < 0 || mesh.uv[i].x() > mesh.uv[far].x()) far = static_cast<int>(i);
    }
  for (size_t i = 0; i < mesh.NumVertices(); ++i)
    if (mesh.uv[i].y() == 0 && mesh.uv[i].x() < mesh.uv[far].x() &&
        (before < 0 || mesh.uv[i].x() > mesh.uv[before].x()))
      before = static_cast<int>(i);
  const Eigen::Vector3d d = (x[far] - x[before]).normalized();
  const Eigen::Vector3d border = kRotation * Eigen::Vector3d(1, 0, 0);
  return std::acos(std::clamp(d.dot(border), -1.0, 1.0));
}

TEST(ContinueUnsupported, ATurnIsNotExtrapolatedPastTheLimit) {
  // A tight roll (R = 50 mm) continued across 100 mm turns 2 rad past the border; max_turn
  // stops the rotation that far beyond the supported patch's mean one.
  const Surface s = Cylinder(50);
  const TriMesh mesh = MakeGridMesh(200, 150, 8);
  std::vector<Eigen::Vector3d> shape;
  std::vector<char> supported;
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    shape.push_back(s.point(mesh.uv[i].cast<double>()));
    supported.push_back(mesh.uv[i].x() < 100);
  }
  ContinuationOptions o = Mode(Continuation::kBending);
  o.max_turn = 10;
  const double free_turn = FarEdgeTurn(mesh, ContinueUnsupported(mesh, shape, supported, o));
  o.max_turn = 0.5;
  const double limited_turn = FarEdgeTurn(mesh, ContinueUnsupported(mesh, shape, supported, o));
  std::printf("far edge turned past the border: %.2f rad free, %.2f rad at max_turn 0.5\n",
              free_turn, limited_turn);
  EXPECT_NEAR(free_turn, 2.0, 0.2);
  EXPECT_LT(limited_turn, 0.5);
}

TEST(ContinuationOptions, CheckRefusesValuesOutOfRange) {
  using testing::ExpectRefused;
  using O = ContinuationOptions;
  ExpectRefused<O>("neighbours", [](O& o) { o.neighbours = 2; });
  ExpectRefused<O>("rotation_neighbours", [](O& o) { o.rotation_neighbours = 0; });
  ExpectRefused<O>("trend_neighbours", [](O& o) { o.trend_neighbours = 1; });
  ExpectRefused<O>("max_turn", [](O& o) { o.max_turn = -0.1; });
}

TEST(ContinueUnsupported, TooLittleSupportChangesNothingAndSizesAreChecked) {
  const TriMesh mesh = BumpTemplate();
  std::vector<Eigen::Vector3d> shape(mesh.NumVertices(), Eigen::Vector3d(1, 2, 3));
  std::vector<char> supported(mesh.NumVertices(), 0);
  supported[0] = supported[1] = 1;
  EXPECT_EQ(ContinueUnsupported(mesh, shape, supported), shape);
  supported.pop_back();
  EXPECT_THROW(ContinueUnsupported(mesh, shape, supported), Error);
}

}  // namespace
}  // namespace defrecon
