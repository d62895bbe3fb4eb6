#include "reconstruction/object_reconstruction.h"

#include <Eigen/LU>
#include <algorithm>
#include <cstdio>
#include <limits>
#include <optional>

#include "sft/deformation_model.h"
#include "sft/rolled_start.h"
#include "util/error.h"
#include "util/option_check.h"
#include "util/progress.h"

namespace defrecon {

namespace {

// Vertices with at least `matches` inliers within `radius_mm` in the template.
std::vector<char> SupportedVertices(const TriMesh& templ, const std::vector<WarpMatch>& inliers,
                                    double radius_mm, int matches) {
  const double r2 = radius_mm * radius_mm;
  std::vector<char> supported(templ.NumVertices(), 0);
  for (size_t i = 0; i < templ.NumVertices(); ++i) {
    const Eigen::Vector2d v = templ.uv[i].cast<double>();
    int count = 0;
    for (const WarpMatch& m : inliers)
      if ((m.uv - v).squaredNorm() <= r2 && ++count >= matches) break;
    supported[i] = count >= matches;
  }
  return supported;
}

// The refinement's options for an object of `kind` in a photo taken with `camera`.
RefineOptions RefineOptionsFor(const ReconstructionOptions& options, const Camera& camera,
                               DeformationKind kind) {
  RefineOptions refine = options.refine_options;
  if (camera.IsDefault()) refine.isometry_weight = options.uncalibrated_isometry_weight;
  if (camera.IsDefault() || kind == DeformationKind::kExtensible)
    refine.function_tolerance = options.slow_function_tolerance;
  return refine;
}

// What the stages of one object's reconstruction read: the warp's inlier matches seen
// through the mesh, the template's metric and the warp in normalised image coordinates
// (`input` refers to the others, hence no copies).
struct ObjectData {
  ObjectData(const TriMesh& templ, const std::vector<Eigen::Vector3f>& face_metric,
             const ObjectFeatures& features, const WarpResult& warp, const Camera& camera,
             const ReconstructionOptions& options, bool rigid)
      : observations(InlierObservations(templ, features, warp)),
        // A rigid pose needs no metric (the analytical starts do).
        metric(rigid ? std::vector<Eigen::Matrix2d>() : VertexMetrics(templ, face_metric)),
        Kinv(camera.K.inverse()),
        // eta = K^-1 (W(p); 1) and d eta / dp = K^-1 (2x2 part) dW/dp: K is affine.
        input{templ,
              metric,
              [this, &warp](const Eigen::Vector2d& p) {
                const TpsWarp::Derivatives d = warp.warp.Evaluate(p);
                WarpSample w;
                w.eta = (Kinv * Eigen::Vector3d(d.value.x(), d.value.y(), 1.0)).head<2>();
                w.jacobian = Kinv.topLeftCorner<2, 2>() * d.jacobian;
                return w;
              },
              observations,
              camera.K,
              options.max_reprojection_rms_px} {}
  ObjectData(const ObjectData&) = delete;
  ObjectData& operator=(const ObjectData&) = delete;

  static std::vector<MeshObservation> InlierObservations(const TriMesh& templ,
                                                         const ObjectFeatures& features,
                                                         const WarpResult& warp) {
    std::vector<MeshObservation> observations;
    for (const WarpMatch& m : warp.inliers) {
      if (m.object_feature < 0 || m.object_feature >= static_cast<int>(features.size())) continue;
      const SurfacePoint& s = features.locations[m.object_feature];
      if (s.face < 0 || s.face >= static_cast<int>(templ.NumFaces())) continue;
      observations.push_back({s.face, s.barycentric.cast<double>(), m.px_undistorted});
    }
    return observations;
  }

  const std::vector<MeshObservation> observations;
  const std::vector<Eigen::Matrix2d> metric;
  const Eigen::Matrix3d Kinv;
  const SftInput input;
};

// The photometric stage when `photometry` allows it, then the mesh, the checks and the
// confidence of the refined shape `vertices`: every figure these set is set anew.
void FinishReconstruction(const TriMesh& templ, const WarpResult& warp, const Camera& camera,
                          const ReconstructionOptions& options, const Deformation& deformation,
                          const DeformationModel& model, const ObjectData& data,
                          std::vector<Eigen::Vector3d> vertices, const ObjectPhotometry* photometry,
                          ObjectReconstruction& out) {
  out.accepted = false;
  out.reason.clear();
  out.mesh = TriMesh();
  out.photometric = {};
  out.confidence = {};
  out.confidence_figures = {};
  const std::vector<MeshObservation>& observations = data.observations;
  // Few matches leave parts of the shape to the continuation and the model, and an
  // extensible object's stretch to its stiffness; the texture's edges still say where each
  // part projects.
  if (photometry && photometry->photo && !photometry->texture.empty() && options.refine &&
      !camera.IsDefault() &&
      options.photometric.Applies(deformation.kind, static_cast<int>(warp.inliers.size()))) {
    Stopwatch photometric_clock;
    const std::vector<TextureSample> samples =
        SampleTexture(templ, photometry->texture, photometry->px_per_mm,
                      ProjectedScale(templ, vertices, camera.K), options.photometric);
    const std::vector<char> visible = VisibleSamples(
        templ, vertices, samples, observations, camera.K, photometry->photo->width(),
        photometry->photo->height(), photometry->occluders, &out.photometric.occluded);
    out.photometric.samples = static_cast<int>(samples.size());
    out.photometric.visible = static_cast<int>(std::count(visible.begin(), visible.end(), 1));
    if (out.photometric.visible >= kMinPhotometricSamples) {
      RefineOptions refine = RefineOptionsFor(options, camera, deformation.kind);
      refine.max_iterations = options.photometric.max_iterations;
      std::vector<double> shading;
      refine.extra_energy = [&](std::vector<Eigen::Vector3d>& x, double num_observations,
                                ceres::Problem& problem) {
        AddPhotometricEnergy(templ, x, samples, visible, *photometry->photo, camera.K,
                             options.photometric, num_observations, shading, problem);
      };
      RefineReport report;
      vertices = model.Refine(data.input, vertices, refine, &report);
      out.photometric.applied = true;
      out.photometric.iterations = report.iterations;
      out.refine.reprojection_rms_px = report.reprojection_rms_px;
      out.refine.isometry_rms = report.isometry_rms;
    }
    out.photometric.ms = photometric_clock.Ms();
  }
  out.mesh.faces = templ.faces;
  out.mesh.uv = templ.uv;
  out.mesh.vertices.reserve(vertices.size());
  for (const auto& v : vertices) {
    if (!(v.z() > 0) || !v.allFinite()) {
      out.reason = "degenerate reconstruction: part of the surface is behind the camera";
      return;
    }
    out.mesh.vertices.push_back(v.cast<float>());
  }
  if (out.refine.reprojection_rms_px > options.max_reprojection_rms_px) {
    char text[160];
    std::snprintf(text, sizeof(text), "reprojection RMS %.1f px exceeds %.1f px",
                  out.refine.reprojection_rms_px, options.max_reprojection_rms_px);
    out.reason = text;
    return;
  }
  out.accepted = true;
  ConfidenceInputs confidence{&templ, &warp.inliers, &out.analytic, &vertices, camera.K};
  confidence.supported_vertices = out.supported_vertices;
  confidence.reprojection_rms_px = out.refine.reprojection_rms_px;
  confidence.rigid_reprojection_rms_px = out.rigid_reprojection_rms_px;
  confidence.isometry_rms = out.refine.isometry_rms;
  confidence.refine_converged = !options.refine || out.refine.converged;
  out.confidence_figures = ComputeConfidenceFigures(confidence);
  out.confidence = AssessConfidence(out.confidence_figures, options.confidence_model
                                                                ? *options.confidence_model
                                                                : ConfidenceModel::Calibrated());
  out.mesh.quality = out.confidence.vertex_quality;
}

}  // namespace

void ReconstructionOptions::Check() const {
  refine_options.Check();
  continuation.Check();
  roll_search.Check();
  photometric.Check();
  const char* where = "ReconstructionOptions";
  CheckAtLeast(where, "uncalibrated_isometry_weight", uncalibrated_isometry_weight, 0);
  CheckPositive(where, "slow_function_tolerance", slow_function_tolerance);
  CheckFinite(where, "support_radius_mm", support_radius_mm);  // negative: no support test
  CheckAtLeast(where, "support_matches", support_matches, 1);
  CheckAtLeast(where, "rigid_max_rms_ratio", rigid_max_rms_ratio, 0);
  CheckAtLeast(where, "analytic_max_rms_ratio", analytic_max_rms_ratio, 1);
  CheckInRange(where, "min_valid_fraction", min_valid_fraction, 0, 1);
  CheckPositive(where, "max_reprojection_rms_px", max_reprojection_rms_px);
}

ObjectReconstruction ReconstructObject(const TriMesh& templ,
                                       const std::vector<Eigen::Vector3f>& face_metric,
                                       const ObjectFeatures& features, const WarpResult& warp,
                                       const Camera& camera, const ReconstructionOptions& options,
                                       const Deformation& deformation,
                                       const ObjectPhotometry* photometry) {
  options.Check();
  ObjectReconstruction out;
  out.deformation = deformation.kind;
  if (!warp.has_warp || warp.status != WarpStatus::kAccepted) {
    out.reason = warp.reason.empty() ? "no accepted warp" : warp.reason;
    return out;
  }
  const std::unique_ptr<DeformationModel> model = MakeDeformationModel(deformation);
  Stopwatch clock;
  const bool rigid = deformation.kind == DeformationKind::kRigid;
  const ObjectData data(templ, face_metric, features, warp, camera, options, rigid);
  const std::vector<MeshObservation>& observations = data.observations;
  const SftInput& input = data.input;
  // Carrying the bending on suits sheets whose edges keep their lengths (isometric,
  // extensible); a non-developable object's template is its rest shape, the better guess for
  // its hidden side, and a conformal map's scale is not in the template's edges (on make eval
  // both did better continued by the template); nor is a relief's, which keeps its footprint.
  ContinuationOptions continuation = options.continuation;
  // The models whose shapes are the template bent (isometric, extensible): a carried-on bend
  // and a roll are such shapes.
  const bool bends_template = deformation.kind != DeformationKind::kConformal &&
                              deformation.kind != DeformationKind::kRelief;
  if (!face_metric.empty() || !bends_template) continuation.mode = Continuation::kTemplate;
  std::string start_failure;
  AnalyticShape shape = model->Start(input, &start_failure);
  std::vector<char> supported;
  if (!rigid && options.support_radius_mm >= 0 && !shape.vertices.empty()) {
    supported =
        SupportedVertices(templ, warp.inliers, options.support_radius_mm, options.support_matches);
    out.supported_vertices = static_cast<int>(std::count(supported.begin(), supported.end(), 1));
    // The analytical start is continued by the template: its border is where the warp's
    // derivatives are least certain, too unsure a bend to carry on (that is done below, from
    // the refined shape).
    ContinuationOptions rest = continuation;
    rest.mode = Continuation::kTemplate;
    shape.vertices = ContinueUnsupported(templ, shape.vertices, supported, rest);
  } else {
    out.supported_vertices = static_cast<int>(templ.NumVertices());
  }
  out.analytic = shape.vertices;
  out.valid_vertices = shape.num_valid;
  out.analytic_ms = clock.Ms();
  if (shape.vertices.empty()) {
    out.reason = start_failure;
    return out;
  }
  out.analytic_reprojection_rms_px = ReprojectionRms(templ, shape.vertices, observations, camera.K);
  // Starting shapes: the model's analytical one, and the template posed rigidly unless it
  // reprojects far worse (then the object clearly deformed). A degenerate warp rejects the
  // hypothesis whatever the rigid pose says: the warp is what detect-warp accepted.
  struct Start {
    const char* name;
    std::vector<Eigen::Vector3d> vertices;
    double reprojection_rms_px;
  };
  std::vector<Start> starts;
  const double valid_fraction =
      templ.NumVertices() ? static_cast<double>(shape.num_valid) / templ.NumVertices() : 0.0;
  if (valid_fraction >= options.min_valid_fraction)
    starts.push_back(
        {rigid ? "rigid" : "analytic", shape.vertices, out.analytic_reprojection_rms_px});
  if (rigid) out.rigid_reprojection_rms_px = out.analytic_reprojection_rms_px;
  Stopwatch pose_clock;
  std::vector<Eigen::Vector3d> posed;
  std::vector<Eigen::Vector3d> roll_reference;  // the fitted roll, when it is a start
  const bool given = options.start_shape != nullptr;
  if (given && options.start_shape->size() != templ.NumVertices())
    Fail("ReconstructionOptions", "start_shape", "one position per template vertex");
  if (given && !starts.empty())
    starts = {{"given", *options.start_shape,
               ReprojectionRms(templ, *options.start_shape, observations, camera.K)}};
  if (!rigid && options.rigid_hypothesis && !starts.empty() && !given) {
    posed = PoseTemplate(input);
    if (!posed.empty())
      out.rigid_reprojection_rms_px = ReprojectionRms(templ, posed, observations, camera.K);
    if (out.rigid_reprojection_rms_px > options.rigid_max_rms_ratio * starts[0].reprojection_rms_px)
      posed.clear();
  }
  // A sheet bent far, or matched over too little of it, can have both starts outside the
  // right basin (on hard sets the truth refines to a cost many times lower than either's):
  // the template rolled into the cylinder that best explains the matches replaces the flat
  // one when it reprojects them better (capped errors: a few bad matches must not decide).
  const bool rollable =
      !rigid && !given && face_metric.empty() && bends_template && options.rolled_start;
  if (rollable && !starts.empty()) {
    // The roll is fitted for isometric sheets in calibrated photos only. Fitted at the sampled
    // focal length, it holds the refinement there (bench/focal_set.sh at d7a2389: median
    // focal error 1.18% against 0.65%); fitted as an isometry to a stretched sheet, it did
    // worse than the grid's (make eval p15 at d7a2389: 1.45% against 1.39% scale-aligned).
    RollSearchOptions roll_search = options.roll_search;
    const bool fitted = !camera.IsDefault() && deformation.kind == DeformationKind::kIsometric &&
                        roll_search.fit_iterations > 0;
    if (!fitted) roll_search.fit_iterations = 0;
    RolledPose rolled = PoseRolledTemplate(input, roll_search);
    if (!rolled.vertices.empty()) {
      out.rolled = {rolled.direction_deg, rolled.bend_deg,
                    ReprojectionRms(templ, rolled.vertices, observations, camera.K)};
      if (posed.empty() ||
          rolled.capped_rms_px <
              ReprojectionRms(templ, posed, observations, camera.K, input.inlier_threshold_px)) {
        // Each refinement is most of an object's time. Beside a fitted roll the analytical
        // start is not refined: it won there only by a hair of cost (9302 at 8c286ac: 7 of
        // 73 objects, all within 1.5%), and without it every hard-set mean error and make
        // eval figure is the same or lower (at c2e56d6: 9302 0.337 -> 0.332%, p05 poster
        // 0.125 -> 0.056%). Beside the grid's roll (extensible sheets, uncalibrated photos)
        // it is dropped only when it reprojects far worse: it never won from there
        // (539c5ba), and an extensible sheet needs it (make eval p12 at c2e56d6: 0.19%
        // scale-aligned, 1.9% without).
        if ((fitted && options.refine) || ReprojectionRms(templ, starts[0].vertices, observations,
                                                          camera.K, input.inlier_threshold_px) >
                                              options.analytic_max_rms_ratio * rolled.capped_rms_px)
          starts.clear();
        if (fitted && options.roll_continuation) roll_reference = rolled.vertices;
        starts.push_back({"rolled", std::move(rolled.vertices), out.rolled.reprojection_rms_px});
        posed.clear();
      }
    }
  }
  // A non-developable object's template is its rest shape in 3D, and a squashed or puffed
  // one stays near it: the posed template is in the right basin. Its surface stretches, which
  // the isometric model does not allow, and from the analytical start the refinement found
  // lower costs at wrong depths: where that start won, the result had 1.5-4.6x the error of the
  // template posed rigidly (make eval p11 1.86% against 0.86%; cushions of hard sets 9401 / 9402).
  // So when the pose is kept (it reprojects within rigid_max_rms_ratio of the analytical
  // start), it is the only start refined: against 4333a60 the cushions' mean error 0.925 -> 0.818%
  // over those two sets (median 0.656 -> 0.629%), p11 1.86 -> 0.90%, every other cushion of
  // make eval and every cushion at rest the same, sheets untouched.
  if (!posed.empty() && !face_metric.empty() && options.refine) starts.clear();
  if (!posed.empty()) starts.push_back({"rigid", std::move(posed), out.rigid_reprojection_rms_px});
  out.pose_ms = pose_clock.Ms();
  char text[160];
  if (starts.empty()) {
    std::snprintf(text, sizeof(text),
                  "degenerate warp: analytical depth defined at %.0f%% of the vertices (< %.0f%%)",
                  100 * valid_fraction, 100 * options.min_valid_fraction);
    out.reason = text;
    return out;
  }
  // Each start refined; the lowest final cost wins (without refinement: the lowest
  // reprojection error).
  std::vector<Eigen::Vector3d> vertices;
  double best = std::numeric_limits<double>::infinity();
  Stopwatch refine_clock;
  for (const Start& start : starts) {
    if (!options.refine) {
      if (start.reprojection_rms_px < best) {
        best = start.reprojection_rms_px;
        vertices = start.vertices;
        out.initial_shape = start.name;
        out.refine.reprojection_rms_px = start.reprojection_rms_px;
        out.refine.isometry_rms = IsometryRms(templ, vertices);
      }
      continue;
    }
    const RefineOptions refine = RefineOptionsFor(options, camera, deformation.kind);
    RefineReport report;
    std::vector<Eigen::Vector3d> refined = model->Refine(input, start.vertices, refine, &report);
    if (report.final_cost < best) {
      best = report.final_cost;
      vertices = std::move(refined);
      out.refine = report;
      out.initial_shape = start.name;
    }
  }
  // The unsupported part continued from the refined supported part (better determined than
  // the analytical one, and the only bent one when the rigid start won). Not refined again: no
  // match sees that part, the continuation keeps its lengths, and a second refinement let the
  // seam's strain pull on the matched part, at twice the cost.
  if (out.supported_vertices > 0 &&
      out.supported_vertices < static_cast<int>(templ.NumVertices()) &&
      continuation.mode == Continuation::kBending) {
    if (out.initial_shape == "rolled" && !roll_reference.empty()) {
      // The fitted roll, moved onto the refined matched part around each unmatched vertex:
      // a generalised cylinder fitted to every match is a better guess far from them than
      // the bend's trend at the border of the matched part (README, Starting shapes).
      ContinuationOptions follow = continuation;
      follow.mode = Continuation::kTemplate;
      vertices = ContinueUnsupported(templ, vertices, supported, follow, &roll_reference);
    } else {
      vertices = ContinueUnsupported(templ, vertices, supported, continuation);
    }
    out.refine.isometry_rms = IsometryRms(templ, vertices);
  }
  if (options.refine) out.refine_ms = refine_clock.Ms();
  out.shape_before_texture = vertices;
  FinishReconstruction(templ, warp, camera, options, deformation, *model, data, std::move(vertices),
                       photometry, out);
  return out;
}

void AlignObjectTexture(const TriMesh& templ, const std::vector<Eigen::Vector3f>& face_metric,
                        const ObjectFeatures& features, const WarpResult& warp,
                        const Camera& camera, const ReconstructionOptions& options,
                        const Deformation& deformation, const ObjectPhotometry& photometry,
                        ObjectReconstruction* r) {
  if (r->shape_before_texture.empty()) return;
  const std::unique_ptr<DeformationModel> model = MakeDeformationModel(deformation);
  const ObjectData data(templ, face_metric, features, warp, camera, options,
                        deformation.kind == DeformationKind::kRigid);
  FinishReconstruction(templ, warp, camera, options, deformation, *model, data,
                       r->shape_before_texture, &photometry, *r);
}

}  // namespace defrecon
