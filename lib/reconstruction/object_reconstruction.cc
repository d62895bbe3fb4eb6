#include "reconstruction/object_reconstruction.h"

#include <Eigen/LU>
#include <cstdio>

#include "sft/isometric_sft.h"
#include "util/progress.h"

namespace defrecon {

ObjectReconstruction ReconstructObject(const TriMesh& templ,
                                       const std::vector<Eigen::Vector3f>& face_metric,
                                       const ObjectFeatures& features, const WarpResult& warp,
                                       const Camera& camera, const ReconstructionOptions& options) {
  ObjectReconstruction out;
  if (!warp.has_warp || warp.status != WarpStatus::kAccepted) {
    out.reason = warp.reason.empty() ? "no accepted warp" : warp.reason;
    return out;
  }
  const Eigen::Matrix3d Kinv = camera.K.inverse();
  const Eigen::Matrix2d Kinv2 = Kinv.topLeftCorner<2, 2>();
  Stopwatch clock;
  // eta = K^-1 (W(p); 1) and d eta / dp = K^-1 (2x2 part) dW/dp: K is affine.
  const auto sample = [&](const Eigen::Vector2d& p) {
    const TpsWarp::Derivatives d = warp.warp.Evaluate(p);
    WarpSample w;
    w.eta = (Kinv * Eigen::Vector3d(d.value.x(), d.value.y(), 1.0)).head<2>();
    w.jacobian = Kinv2 * d.jacobian;
    return w;
  };
  const AnalyticShape shape = SolveIsometricShape(templ, VertexMetrics(templ, face_metric), sample);
  out.analytic = shape.vertices;
  out.valid_vertices = shape.num_valid;
  out.analytic_ms = clock.Ms();

  std::vector<MeshObservation> observations;
  for (const WarpMatch& m : warp.inliers) {
    if (m.object_feature < 0 || m.object_feature >= static_cast<int>(features.size())) continue;
    const SurfacePoint& s = features.locations[m.object_feature];
    if (s.face < 0 || s.face >= static_cast<int>(templ.NumFaces())) continue;
    observations.push_back({s.face, s.barycentric.cast<double>(), m.px_undistorted});
  }
  out.analytic_reprojection_rms_px = ReprojectionRms(templ, shape.vertices, observations, camera.K);

  const double valid_fraction =
      templ.NumVertices() ? static_cast<double>(shape.num_valid) / templ.NumVertices() : 0.0;
  char text[160];
  if (valid_fraction < options.min_valid_fraction) {
    std::snprintf(text, sizeof(text),
                  "degenerate warp: analytical depth defined at %.0f%% of the vertices (< %.0f%%)",
                  100 * valid_fraction, 100 * options.min_valid_fraction);
    out.reason = text;
    return out;
  }
  std::vector<Eigen::Vector3d> vertices = shape.vertices;
  if (options.refine) {
    Stopwatch refine_clock;
    RefineOptions refine = options.refine_options;
    if (camera.IsDefault()) refine.isometry_weight = options.uncalibrated_isometry_weight;
    vertices = RefineShape(templ, shape.vertices, observations, camera.K, refine, &out.refine);
    out.refine_ms = refine_clock.Ms();
  } else {
    out.refine.reprojection_rms_px = out.analytic_reprojection_rms_px;
    out.refine.isometry_rms = IsometryRms(templ, vertices);
  }
  out.mesh.faces = templ.faces;
  out.mesh.uv = templ.uv;
  out.mesh.vertices.reserve(vertices.size());
  for (const auto& v : vertices) {
    if (!(v.z() > 0) || !v.allFinite()) {
      out.reason = "degenerate reconstruction: part of the surface is behind the camera";
      return out;
    }
    out.mesh.vertices.push_back(v.cast<float>());
  }
  if (out.refine.reprojection_rms_px > options.max_reprojection_rms_px) {
    std::snprintf(text, sizeof(text), "reprojection RMS %.1f px exceeds %.1f px",
                  out.refine.reprojection_rms_px, options.max_reprojection_rms_px);
    out.reason = text;
    return out;
  }
  out.accepted = true;
  return out;
}

}  // namespace defrecon
