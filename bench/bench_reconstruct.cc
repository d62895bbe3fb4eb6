// Per-object reconstruction time (analytical SfT + Ceres refinement) for a ~500-vertex
// template, with the feature-extraction floor of a 1280x720 photo measured in the same run.
// Issue target: <= 50 ms per object. Accuracy is printed too, so a faster setting that
// loses accuracy shows.
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <random>

#include "bench_timing.h"
#include "features/sift_extractor.h"
#include "objectdb/object_database.h"
#include "reconstruction/object_reconstruction.h"
#include "sft/continuation.h"
#include "warp/tps_warp.h"

using namespace defrecon;

namespace {

// A 250 x 200 mm sheet rolled (radius 150 mm) and posed at 600 mm.
Eigen::Vector3d Truth(const Eigen::Vector2d& p) {
  static const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.35, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()).toRotationMatrix();
  const double r = 150, a = (p.x() - 125) / r;
  return R * Eigen::Vector3d(r * std::sin(a), p.y() - 100, r * (1 - std::cos(a))) +
         Eigen::Vector3d(-20, 10, 600);
}

// The same sheet flat and tilted at 700 mm: a board, for the rigid model.
Eigen::Vector3d BoardTruth(const Eigen::Vector2d& p) {
  static const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.6, Eigen::Vector3d(1.0, 0.4, 0.1).normalized()).toRotationMatrix();
  return R * Eigen::Vector3d(p.x() - 125, p.y() - 100, 0) + Eigen::Vector3d(30, -15, 700);
}

// 1500 features spread over the template (over u < max_u only: the rest unmatched, as a far
// side turned away), seen on `truth` with 1 px noise, and the TPS warp of their matches.
struct Scene {
  ObjectFeatures features;
  WarpResult warp;
  double fit_ms = 0;
};
Scene MakeScene(const TriMesh& templ, const Camera& camera,
                Eigen::Vector3d (*truth)(const Eigen::Vector2d&), double max_u = 250) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, max_u), v(0, 200);
  std::normal_distribution<double> noise(0, 1.0);
  const UvLocator locator(templ);
  Scene sc;
  std::vector<Eigen::Vector2d> uv, px;
  for (int i = 0; i < 1500; ++i) {
    const Eigen::Vector2d p(u(rng), v(rng));
    const auto where = locator.Locate(p.cast<float>());
    if (!where) continue;
    const Eigen::Vector3d x = camera.K * truth(p);
    const Eigen::Vector2d pixel = x.head<2>() / x.z() + Eigen::Vector2d(noise(rng), noise(rng));
    sc.features.keypoints.push_back({float(p.x()), float(p.y()), 1, 0});
    sc.features.points.emplace_back(float(p.x()), float(p.y()), 0.0f);
    sc.features.locations.push_back(*where);
    WarpMatch m;
    m.object_feature = static_cast<int>(sc.features.locations.size()) - 1;
    m.uv = p;
    m.px = m.px_undistorted = pixel;
    sc.warp.inliers.push_back(m);
    uv.push_back(p);
    px.push_back(pixel);
  }
  sc.features.descriptors =
      Descriptors::Zero(static_cast<Eigen::Index>(sc.features.keypoints.size()), kDescriptorDim);
  TpsFit fit;
  sc.fit_ms = MedianMs(1, [&] {
    fit = FitTps(MakeTpsGrid({0, 0}, {250, 200}, 8), uv, px, TpsFitOptions());
  });
  sc.warp.name = "sheet";
  sc.warp.status = WarpStatus::kAccepted;
  sc.warp.has_warp = true;
  sc.warp.warp = fit.warp;
  return sc;
}

double RmseMm(const TriMesh& templ, const TriMesh& mesh,
              Eigen::Vector3d (*truth)(const Eigen::Vector2d&)) {
  double sum = 0;
  for (size_t i = 0; i < templ.NumVertices(); ++i)
    sum += (mesh.vertices[i].cast<double>() - truth(templ.uv[i].cast<double>())).squaredNorm();
  return std::sqrt(sum / templ.NumVertices());
}

}  // namespace

int main() {
  Camera camera = DefaultCamera(1280, 720);
  camera.K(0, 0) = camera.K(1, 1) = 1000;
  camera.source = "bench_reconstruct";  // a known camera, not the uncalibrated guess
  TriMesh templ = MakeGridMesh(250, 200, GridSpacingFor(250, 200, 500));
  const Scene sheet = MakeScene(templ, camera, Truth);
  const ObjectFeatures& features = sheet.features;
  const WarpResult& warp = sheet.warp;

  // The floor: SIFT on a 1280x720 photo (one core, as the reconstruction).
  cv::setNumThreads(1);
  cv::Mat photo(720, 1280, CV_8UC3);
  cv::randu(photo, 0, 255);
  cv::GaussianBlur(photo, photo, cv::Size(0, 0), 2.0);
  size_t num_features = 0;
  const double sift_ms =
      MedianMs(1, [&] { num_features = ExtractFeatures(photo, SiftOptions()).size(); });

  std::printf("template: %zu vertices, %zu faces; %zu matches (1 px noise); TPS fit %.1f ms\n",
              templ.NumVertices(), templ.NumFaces(), warp.inliers.size(), sheet.fit_ms);
  std::printf("floor: SIFT on 1280x720, %zu features: %.1f ms\n", num_features, sift_ms);
  std::printf("%-24s %10s %10s %10s %12s %8s\n", "setting", "analytic", "refine", "total",
              "rmse mm", "ratio");
  // Each setting changes the defaults (RefineOptions) in one respect.
  const RefineOptions defaults;
  struct Setting {
    const char* name;
    bool refine;
    RefineOptions refine_options;
  };
  const auto with = [&](auto change) {
    RefineOptions o = defaults;
    change(o);
    return o;
  };
  const Setting settings[] = {
      {"analytic only", false, defaults},
      {"refined (default)", true, defaults},
      {"converged (1e-5, 100 it)", true, with([](RefineOptions& o) {
         o.function_tolerance = 1e-5;
         o.max_iterations = 100;
       })},
      {"isometry 100", true, with([](RefineOptions& o) { o.isometry_weight = 100; })},
      {"isometry 10000", true, with([](RefineOptions& o) { o.isometry_weight = 10000; })},
      {"+ bending 0.5", true, with([](RefineOptions& o) { o.bending_weight = 0.5; })}};
  double default_total = 0;
  for (const Setting& s : settings) {
    ReconstructionOptions options;
    options.refine = s.refine;
    options.refine_options = s.refine_options;
    ObjectReconstruction r;
    const double total =
        MedianMs(5, [&] { r = ReconstructObject(templ, {}, features, warp, camera, options); });
    if (&s == &settings[1]) default_total = total;
    std::printf("%-24s %10.1f %10.1f %10.1f %12.3f %8.3f\n", s.name, r.analytic_ms, r.refine_ms,
                total, RmseMm(templ, r.mesh, Truth), total / sift_ms);
  }
  // The sheet unmatched past u = 175 (30%): that part continued from the matched one, by the
  // template or by carrying its bending on.
  const Scene partial = MakeScene(templ, camera, Truth, 175);
  for (Continuation mode : {Continuation::kTemplate, Continuation::kBending}) {
    ReconstructionOptions options;
    options.continuation.mode = mode;
    ObjectReconstruction r;
    const double total = MedianMs(5, [&] {
      r = ReconstructObject(templ, {}, partial.features, partial.warp, camera, options);
    });
    std::printf(
        "%-24s %10.1f %10.1f %10.1f %12.3f %8.3f\n",
        mode == Continuation::kTemplate ? "30% unmatched, template" : "30% unmatched, bending",
        r.analytic_ms, r.refine_ms, total, RmseMm(templ, r.mesh, Truth), total / sift_ms);
  }
  // The continuation's own share: each mode alone on the true shape, the vertices past
  // u = 185 (about those the support test leaves unsupported here) to continue.
  {
    std::vector<Eigen::Vector3d> truth;
    std::vector<char> supported;
    for (size_t i = 0; i < templ.NumVertices(); ++i) {
      truth.push_back(Truth(templ.uv[i].cast<double>()));
      supported.push_back(templ.uv[i].x() < 185);
    }
    for (Continuation mode : {Continuation::kTemplate, Continuation::kBending}) {
      ContinuationOptions options;
      options.mode = mode;
      std::vector<Eigen::Vector3d> out;
      const double ms =
          MedianMs(5, [&] { out = ContinueUnsupported(templ, truth, supported, options); });
      double sum = 0;
      int count = 0;
      for (size_t i = 0; i < out.size(); ++i)
        if (!supported[i]) {
          sum += (out[i] - truth[i]).squaredNorm();
          ++count;
        }
      std::printf("continuation alone, %-8s %.2f ms, %d vertices continued %.2f mm RMS off\n",
                  mode == Continuation::kTemplate ? "template" : "bending", ms, count,
                  std::sqrt(sum / count));
    }
  }
  // The rigid model on a board: PnP and the 6-DoF refinement (issue target: <= 5 ms, pose
  // within 0.5% of the distance, shape within 0.3% of the diagonal).
  const Scene board = MakeScene(templ, camera, BoardTruth);
  ObjectReconstruction rigid;
  const double rigid_ms = MedianMs(21, [&] {
    rigid = ReconstructObject(templ, {}, board.features, board.warp, camera,
                              ReconstructionOptions(), {DeformationKind::kRigid, std::nullopt});
  });
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& v : rigid.mesh.vertices)
    centre += v.cast<double>() / templ.NumVertices();
  const Eigen::Vector3d true_centre = BoardTruth({125, 100});
  std::printf("%-24s %10.1f %10.1f %10.1f %12.3f %8.3f\n", "rigid model (board)", rigid.analytic_ms,
              rigid.refine_ms, rigid_ms, RmseMm(templ, rigid.mesh, BoardTruth), rigid_ms / sift_ms);
  std::printf(
      "bench_reconstruct: rigid %.2f ms per object (target <= 5), pose %.3f%% of the distance "
      "(<= 0.5), shape %.3f%% of the diagonal (<= 0.3)\n",
      rigid_ms, 100 * (centre - true_centre).norm() / true_centre.norm(),
      100 * RmseMm(templ, rigid.mesh, BoardTruth) / std::hypot(250.0, 200.0));
  std::printf("bench_reconstruct: %.1f ms per object (target <= 50), %.2fx the SIFT floor\n",
              default_total, default_total / sift_ms);
  return 0;
}
