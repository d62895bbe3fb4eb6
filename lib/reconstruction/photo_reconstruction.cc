#include "reconstruction/photo_reconstruction.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <utility>

#include "geometry/rigid_pose.h"
#include "imageio/image_io.h"
#include "model/object_export.h"
#include "reconstruction/overlay.h"
#include "util/error.h"
#include "util/files.h"
#include "util/option_check.h"
#include "util/progress.h"

namespace defrecon {

namespace {

// An accepted warp with what its reconstruction reads from the database.
struct Job {
  const WarpResult* warp = nullptr;
  ObjectRecord record;
  Deformation deformation;  // the record's, or the override of the options
  TriMesh templ;
  std::vector<Eigen::Vector3f> face_metric;
  ObjectFeatures features;
  std::optional<ObjectTexture> texture;
  ObjectPhotometry photometry;
  ObjectReconstruction result;
};

// Objects of a photo are independent. `starts`, when given, holds per job the only shape to
// refine from (ReconstructionOptions::start_shape), or nothing.
using StartShapes = std::vector<const std::vector<Eigen::Vector3d>*>;
void ReconstructAll(std::vector<Job>& jobs, const Camera& camera,
                    const ReconstructionOptions& options, const StartShapes* starts = nullptr) {
  tbb::parallel_for(size_t{0}, jobs.size(), [&](size_t i) {
    Job& j = jobs[i];
    ReconstructionOptions object = options;
    if (starts) object.start_shape = (*starts)[i];
    j.result = ReconstructObject(j.templ, j.face_metric, j.features, *j.warp, camera, object,
                                 j.deformation, &j.photometry);
  });
}

// Pixel bounds (min x, min y, max x, max y) of a camera-frame mesh's projection.
Eigen::Vector4d ProjectedBounds(const TriMesh& mesh, const Eigen::Matrix3d& K) {
  Eigen::Vector4d b(
      std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
      -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity());
  for (const auto& v : mesh.vertices) {
    if (!(v.z() > 0)) continue;
    const Eigen::Vector3d q = K * v.cast<double>();
    const Eigen::Vector2d p = q.head<2>() / q.z();
    b.head<2>() = b.head<2>().cwiseMin(p);
    b.tail<2>() = b.tail<2>().cwiseMax(p);
  }
  return b;
}

// The objects of a photo reasoned about together: those the photometric stage applies to are
// first reconstructed without it, then it runs with, in each one's z-buffer, the photo's other
// accepted objects whose projection meets its own (as first reconstructed), so that its
// texture is not compared with theirs where they lie in front.
void ReconstructWithOccluders(std::vector<Job>& jobs, const Camera& camera,
                              const ReconstructionOptions& options) {
  std::vector<size_t> deferred;
  std::vector<const PhotometricImage*> photo(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i)
    if ((photo[i] = std::exchange(jobs[i].photometry.photo, nullptr))) deferred.push_back(i);
  ReconstructAll(jobs, camera, options);
  if (deferred.empty()) return;
  // The accepted shapes as first reconstructed (the deferred ones change while the stage runs).
  std::vector<TriMesh> first(jobs.size());
  std::vector<Eigen::Vector4d> bounds(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].result.accepted) {
      first[i] = jobs[i].result.mesh;
      bounds[i] = ProjectedBounds(first[i], camera.K);
    }
  for (size_t i : deferred) {
    Job& j = jobs[i];
    j.photometry.photo = photo[i];
    j.photometry.occluders.clear();
    if (!j.result.accepted) continue;  // (its own bounds unknown: the stage sees it alone)
    for (size_t k = 0; k < jobs.size(); ++k) {
      if (k == i || !jobs[k].result.accepted) continue;
      if ((bounds[k].head<2>().array() <= bounds[i].tail<2>().array()).all() &&
          (bounds[i].head<2>().array() <= bounds[k].tail<2>().array()).all())
        j.photometry.occluders.push_back(&first[k]);
    }
  }
  tbb::parallel_for(size_t{0}, deferred.size(), [&](size_t n) {
    Job& j = jobs[deferred[n]];
    AlignObjectTexture(j.templ, j.face_metric, j.features, *j.warp, camera, options, j.deformation,
                       j.photometry, &j.result);
  });
}

// The focal scale of the accepted objects' estimates at half their total inliers, or
// nothing when none was accepted.
std::optional<double> InlierWeightedMedianFocalScale(const std::vector<Job>& jobs) {
  std::vector<std::pair<double, int>> estimates;
  for (const Job& j : jobs)
    if (j.result.accepted)
      estimates.emplace_back(j.result.refine.focal_scale, static_cast<int>(j.warp->inliers.size()));
  if (estimates.empty()) return std::nullopt;
  std::sort(estimates.begin(), estimates.end());
  int total = 0, seen = 0;
  for (const auto& e : estimates) total += e.second;
  for (const auto& e : estimates) {
    seen += e.second;
    if (2 * seen >= total) return e.first;
  }
  return estimates.back().first;
}

// Sampling-based focal length self-calibration (after Bartoli and Collins, "Template-based
// isometric deformable 3D reconstruction with sampling-based focal length self-calibration",
// CVPR 2013): every isometric or relief object reconstructed (the analytical start and, for a
// sheet, the template rolled into the cylinder that best explains its matches at that focal
// length, for a relief its posed template; then a short refinement with the focal length
// fixed) at sampled focal lengths, each sample
// scored by the final cost per inlier, weighted by inliers; an isometric shape explains the
// photo only at the right focal length. From the analytical start alone, a strongly bent
// sheet's 15 iterations end far from its optimum at every focal length, and the costs' noise
// decided: the rolled start (against e4401d4) took focal sets 8001 / 8002 from 18 / 21 to 22 / 23
// photos within 3% (median error 0.65 / 0.57% -> 0.38 / 0.46%, worst 8.8 / 47% -> 10.1 /
// 10.6%) and their objects under 2% from 0.571 / 0.585 to 0.762 / 0.683, for twice the time
// (0.9 -> 1.8 s a photo). `samples` log-spaced over [0.4, 3] x the default (41: 5% apart),
// and a parabola through the best and its neighbours (in log f). The spread is the half
// width, as a factor, of the samples within 10% of the best cost. Dense rather than
// coarse-to-fine: 21 or 15 samples with 9 more between the best one's neighbours were no
// better on 8001 / 8002 (20 / 23 and 22 / 23 within 3%) and the 15 missed one photo's
// minimum (worst 35%). Nothing when no object is isometric or relief.
struct FocalSample {
  double scale = 1, spread = 1;
  // The shape of each object SampleFocalScale reconstructed (MetricObjects, in order) at the
  // best sample, at log-scale shapes_x (scale is the parabola's), empty where it found none.
  std::vector<std::vector<Eigen::Vector3d>> shapes;
  double shapes_x = 0;
};

// The objects whose model fixes their metric (isometric sheets; a relief object's footprint
// fixes its metric as a sheet's lengths do).
std::vector<const Job*> MetricObjects(const std::vector<Job>& jobs) {
  std::vector<const Job*> metric;
  for (const Job& j : jobs)
    if (j.deformation.kind == DeformationKind::kIsometric ||
        j.deformation.kind == DeformationKind::kRelief)
      metric.push_back(&j);
  return metric;
}

// The vertex of the parabola through (-1, a), (0, b), (1, d), in units of their spacing; 0
// when it is not convex.
double ParabolaVertex(double a, double b, double d) {
  const double denominator = a - 2 * b + d;
  return denominator > 0 ? 0.5 * (a - d) / denominator : 0.0;
}

// `camera` with its focal length times e^x.
Camera ScaledFocal(const Camera& camera, double x) {
  Camera c = camera;
  c.K.topRows<2>().leftCols<2>() *= std::exp(x);
  return c;
}

// A camera-frame shape found at log focal scale `from`, moved to log-scale `to`: in depth by
// its mean depth times (e^(to - from) - 1), which keeps its image under weak perspective.
std::vector<Eigen::Vector3d> MovedWithFocal(std::vector<Eigen::Vector3d> shape, double from,
                                            double to) {
  double mean_z = 0;
  for (const auto& v : shape) mean_z += v.z();
  mean_z /= static_cast<double>(std::max<size_t>(shape.size(), 1));
  for (auto& v : shape) v.z() += mean_z * std::expm1(to - from);
  return shape;
}

std::optional<FocalSample> SampleFocalScale(const std::vector<Job>& jobs, const Camera& camera,
                                            const ReconstructionOptions& o, int samples) {
  ReconstructionOptions fixed_focal = o;
  fixed_focal.refine = true;
  fixed_focal.refine_options.refine_focal = false;
  fixed_focal.refine_options.max_iterations = 15;
  fixed_focal.rigid_hypothesis = false;
  // A relief object's posed template is its start (the analytical one finds lower costs at
  // wrong depths).
  ReconstructionOptions fixed_focal_relief = fixed_focal;
  fixed_focal_relief.rigid_hypothesis = true;
  const std::vector<const Job*> metric = MetricObjects(jobs);
  if (metric.empty() || samples < 3) return std::nullopt;
  // The cost at each log-scale (+inf where no object has a shape), and the shapes.
  std::vector<double> x_samples(static_cast<size_t>(samples)), cost(x_samples.size(), 0);
  std::vector<std::vector<std::vector<Eigen::Vector3d>>> shapes(x_samples.size());
  const double lo = std::log(0.4), hi = std::log(3.0);
  tbb::parallel_for(size_t{0}, x_samples.size(), [&](size_t k) {
    x_samples[k] = lo + (hi - lo) * static_cast<double>(k) / (samples - 1);
    const Camera c = ScaledFocal(camera, x_samples[k]);
    double weight = 0;
    shapes[k].resize(metric.size());
    for (size_t m = 0; m < metric.size(); ++m) {
      const Job* j = metric[m];
      const bool relief = j->deformation.kind == DeformationKind::kRelief;
      ObjectReconstruction r =
          ReconstructObject(j->templ, j->face_metric, j->features, *j->warp, c,
                            relief ? fixed_focal_relief : fixed_focal, j->deformation);
      if (r.analytic.empty() || r.refine.iterations == 0) continue;
      cost[k] += r.refine.final_cost;  // per inlier below: the inlier-weighted mean
      weight += static_cast<double>(j->warp->inliers.size());
      shapes[k][m] = std::move(r.shape_before_texture);
    }
    cost[k] = weight > 0 ? cost[k] / weight : std::numeric_limits<double>::infinity();
  });
  const size_t best =
      static_cast<size_t>(std::min_element(cost.begin(), cost.end()) - cost.begin());
  if (!std::isfinite(cost[best])) return std::nullopt;
  double x = x_samples[best];
  if (best > 0 && best + 1 < x_samples.size())
    x += ParabolaVertex(cost[best - 1], cost[best], cost[best + 1]) * (x_samples[1] - x_samples[0]);
  FocalSample out;
  out.scale = std::exp(x);
  double low = x_samples[best], high = x_samples[best];
  for (size_t k = 0; k < x_samples.size(); ++k)
    if (cost[k] <= 1.1 * cost[best])
      low = std::min(low, x_samples[k]), high = std::max(high, x_samples[k]);
  out.spread = std::exp(0.5 * (high - low));
  out.shapes_x = x_samples[best];
  out.shapes = std::move(shapes[best]);
  return out;
}

// The profile of the focal length: at each focal length, the photo's metric objects refined
// from where the profile's last point left them (moved in depth with the focal length, which
// keeps their image under weak perspective), its value their inlier-weighted final cost.
// Started from SampleFocalScale's best sample, walked downhill in log-steps of kProfileStep
// until the cost rises, at most `max_steps` steps, and a parabola through the lowest point and
// its neighbours. Why: the samples' costs are those of separate starts, whose local minima
// differ by more than the focal length changes the cost in a near-affine view (8002 r015, a
// sheet at 1.9x the width: samples 2% apart rose and fell by up to 20%, the best one 10.4%
// long; this walk ends at 2422.7 px against the true 2422.1, e40d037). The bending energy
// (kProfileBending) holds the vertices the matches and the isometry leave free (a flat part
// moves out of its plane at no first-order cost), which otherwise wander for hundreds of
// iterations and keep the profile from converging.
constexpr double kProfileStep = 0.02;
constexpr double kProfileBending = 10;
constexpr int kProfileIterations = 30;
struct ProfileMinimum {
  bool found = false;  // false: no minimum (still falling after the steps allowed): keep the sample
  double x = 0;        // log focal scale of the minimum
  int steps = 0;       // walked beyond the best sample's neighbours
  // The shapes of MetricObjects at the lowest point walked, moved to x (found only).
  std::vector<std::vector<Eigen::Vector3d>> shapes;
  // The minimum's 1-sigma uncertainty in log-scale (FocalEstimate::sigma_factor), 0: unknown.
  double sigma = 0;
};
ProfileMinimum FocalProfileMinimum(const std::vector<Job>& jobs, const Camera& camera,
                                   const ReconstructionOptions& o, const FocalSample& sampled,
                                   int max_steps) {
  const std::vector<const Job*> metric = MetricObjects(jobs);  // sampled.shapes' order
  ReconstructionOptions profile = o;
  profile.refine = true;
  profile.refine_options.refine_focal = false;
  profile.refine_options.max_iterations = kProfileIterations;
  profile.refine_options.bending_weight = kProfileBending;
  profile.slow_function_tolerance = 1e-6;
  const bool report = std::getenv("DEFRECON_FOCAL_REPORT") != nullptr;
  struct Point {
    double x = 0, cost = std::numeric_limits<double>::infinity();
    double inliers = 0;  // of the objects with a shape, the cost's weight
    std::vector<std::vector<Eigen::Vector3d>> shapes;
  };
  // The point at log-scale x, each object from `from`'s shape moved to x.
  const auto evaluate = [&](const Point& from, double x) {
    Point p;
    p.x = x;
    p.shapes.resize(metric.size());
    const Camera c = ScaledFocal(camera, x);
    std::vector<double> costs(metric.size(), 0), weights(metric.size(), 0);
    tbb::parallel_for(size_t{0}, metric.size(), [&](size_t m) {
      if (from.shapes[m].empty()) return;
      const std::vector<Eigen::Vector3d> start = MovedWithFocal(from.shapes[m], from.x, x);
      ReconstructionOptions object = profile;
      object.start_shape = &start;
      ObjectReconstruction r =
          ReconstructObject(metric[m]->templ, metric[m]->face_metric, metric[m]->features,
                            *metric[m]->warp, c, object, metric[m]->deformation);
      if (r.refine.iterations == 0 || r.shape_before_texture.empty()) return;
      costs[m] = r.refine.final_cost;
      weights[m] = static_cast<double>(metric[m]->warp->inliers.size());
      p.shapes[m] = std::move(r.shape_before_texture);
    });
    double cost = 0;
    for (size_t m = 0; m < metric.size(); ++m) cost += costs[m], p.inliers += weights[m];
    if (p.inliers > 0) p.cost = cost / p.inliers;
    if (report) std::fprintf(stderr, "focal profile: %.1f px, cost %.6f\n", c.fx(), p.cost);
    return p;
  };
  Point start;
  start.x = sampled.shapes_x;
  start.shapes = sampled.shapes;
  // Each point is refined from the last one's shape (the first from the best sample's), so
  // the walk follows one basin. The refinement converges slowly, and a point is lower partly
  // for its predecessors' iterations: comparing the points alike, each and its neighbours
  // refined from one state, stopped the walks short where the basin is shallow (focal set
  // 8002: 24 of 28 within 3% against 27, the sheets at 1.9x the width left 4-11% long).
  Point at = evaluate(start, start.x);
  if (!std::isfinite(at.cost)) return {false, 0, 0, {}, 0};
  Point before = evaluate(at, at.x - kProfileStep);
  Point next = evaluate(at, at.x + kProfileStep);
  const bool up = next.cost < before.cost;  // towards the lower neighbour
  if (!up) std::swap(before, next);
  const double step = up ? kProfileStep : -kProfileStep;
  int steps = 0;
  for (; next.cost < at.cost && steps + 1 < max_steps; ++steps) {
    Point further = evaluate(next, next.x + step);
    before = std::move(at);
    at = std::move(next);
    next = std::move(further);
  }
  // Still falling after max_steps: a profile that flat (a near-flat sheet seen nearly
  // square, 8002 r019: walked 24% away and still falling) does not place its minimum better
  // than the samples did.
  if (next.cost < at.cost) return {false, 0, steps + 1, {}, 0};
  double x = at.x, sigma = 0;
  if (std::isfinite(before.cost) && std::isfinite(next.cost)) {
    // A parabola through the three, equally spaced with `at` lowest.
    const double below = up ? before.cost : next.cost, above = up ? next.cost : before.cost;
    x += ParabolaVertex(below, at.cost, above) * kProfileStep;
    // The cost per inlier is the reprojection's variance, so the total's curvature n a over
    // it is the inverse variance of log f (Gauss-Newton).
    const double curvature = (below - 2 * at.cost + above) / (kProfileStep * kProfileStep);
    if (curvature > 0) sigma = std::sqrt(at.cost / (at.inliers * curvature));
  }
  for (auto& shape : at.shapes)
    if (!shape.empty()) shape = MovedWithFocal(std::move(shape), at.x, x);
  return {true, x, steps, std::move(at.shapes), sigma};
}

// A photo without calibration: the focal length sampled (SampleFocalScale), its profile walked
// down from there (FocalProfileMinimum), then every object refined with the focal length free
// from the profile's minimum, and `camera` takes the inlier-weighted median of their
// estimates (`jobs` then hold those reconstructions). The metric objects continue from the
// profile's shapes with its bending energy: the refinement minimises the profile's own cost
// jointly in the shapes and the focal length (RefineVertices' depth-scaled coordinates), in
// the basin the walk found. Against refining each object afresh there (as at ab4e66d), on
// seven focal sets (README, "The refinement after the profile"): 156 against 155 of 161
// photos within 3%, objects under 2% 0.826 against 0.794. A profile that found no minimum
// leaves the sampled value: freed there, the focal length wanders down the flat valley (in a
// trial while writing a3094f7, 8002 r019, a near-flat sheet seen nearly square, went to
// -76%). Without a profile (--focal-profile-steps 0) each object is refined afresh from the
// sample. Returns the camera's new source note, empty when the focal length stays.
std::string EstimateFocalLength(std::vector<Job>& jobs, Camera& camera,
                                const PhotoReconstructionOptions& o,
                                std::optional<FocalEstimate>* estimate) {
  if (!camera.IsDefault() || !o.reconstruction.refine || !o.refine_focal) return "";
  const double default_fx = camera.fx();
  const std::optional<FocalSample> sampled =
      SampleFocalScale(jobs, camera, o.reconstruction, o.focal_samples);
  std::optional<ProfileMinimum> profile;
  if (sampled && o.focal_profile_steps > 0)
    profile = FocalProfileMinimum(jobs, camera, o.reconstruction, *sampled, o.focal_profile_steps);
  const bool profile_minimum = profile && profile->found;
  const double sampled_fx = sampled ? default_fx * sampled->scale : default_fx;
  const double start_fx = profile_minimum ? default_fx * std::exp(profile->x) : sampled_fx;
  camera.K.topRows<2>().leftCols<2>() *= start_fx / default_fx;
  std::optional<double> scale;
  if (!profile || profile_minimum) {
    ReconstructionOptions free_focal = o.reconstruction;
    free_focal.refine_options.refine_focal = true;
    StartShapes starts(jobs.size(), nullptr);
    if (profile_minimum) {
      free_focal.refine_options.bending_weight = kProfileBending;
      const std::vector<const Job*> metric = MetricObjects(jobs);
      for (size_t m = 0; m < metric.size(); ++m)
        if (!profile->shapes[m].empty())
          starts[static_cast<size_t>(metric[m] - jobs.data())] = &profile->shapes[m];
    }
    ReconstructAll(jobs, camera, free_focal, &starts);
    scale = InlierWeightedMedianFocalScale(jobs);
  }
  if (!scale && !sampled) return "";
  if (scale) camera.K.topRows<2>().leftCols<2>() *= *scale;
  if (sampled) {
    *estimate = FocalEstimate{default_fx, sampled_fx, sampled->spread, camera.fx()};
    if (profile_minimum) {
      (*estimate)->profile_px = start_fx, (*estimate)->profile_steps = profile->steps;
      if (profile->sigma > 0) (*estimate)->sigma_factor = std::exp(profile->sigma);
    }
  }
  char note[200];
  if (sampled && profile && !profile->found)
    std::snprintf(note, sizeof(note),
                  "default, focal length sampled to %.1f px (x/ %.3f), kept: its profile was "
                  "still falling after %d steps",
                  sampled_fx, sampled->spread, profile->steps);
  else if (sampled && profile)
    std::snprintf(note, sizeof(note),
                  "default, focal length sampled to %.1f px (x/ %.3f), profile minimum %.1f px "
                  "(%d steps), refined to %.1f px",
                  sampled_fx, sampled->spread, start_fx, profile->steps, camera.fx());
  else if (sampled)
    std::snprintf(note, sizeof(note),
                  "default, focal length sampled to %.1f px (x/ %.3f), refined to %.1f px",
                  sampled_fx, sampled->spread, camera.fx());
  else
    std::snprintf(note, sizeof(note), "default, focal length refined to %.1f px", camera.fx());
  return note;
}

// The figures result.json keeps for an object, accepted or rejected.
Json Figures(const Job& j, bool refined) {
  const ObjectReconstruction& r = j.result;
  Json figures = {{"deformation", ToString(r.deformation)},
                  {"analytic_reprojection_rms_px", r.analytic_reprojection_rms_px},
                  {"valid_vertices", r.valid_vertices},
                  {"supported_vertices", r.supported_vertices},
                  {"rigid_reprojection_rms_px", r.rigid_reprojection_rms_px},
                  {"initial_shape", r.initial_shape},
                  {"vertices", j.templ.NumVertices()},
                  {"refined", refined},
                  {"refine_iterations", r.refine.iterations},
                  {"isometry_rms", r.refine.isometry_rms},
                  {"analytic_ms", r.analytic_ms},
                  {"pose_ms", r.pose_ms},
                  {"refine_ms", r.refine_ms}};
  if (r.rolled.reprojection_rms_px >= 0)
    figures["rolled"] = {{"direction_deg", r.rolled.direction_deg},
                         {"bend_deg", r.rolled.bend_deg},
                         {"reprojection_rms_px", r.rolled.reprojection_rms_px}};
  if (r.photometric.samples > 0)
    figures["photometric"] = {
        {"applied", r.photometric.applied},         {"samples", r.photometric.samples},
        {"visible_samples", r.photometric.visible}, {"occluded_samples", r.photometric.occluded},
        {"iterations", r.photometric.iterations},   {"ms", r.photometric.ms}};
  if (r.deformation == DeformationKind::kExtensible && r.refine.model_parameters.size() == 3)
    figures["stretch"] = r.refine.model_parameters;
  if (r.deformation == DeformationKind::kRigid && r.accepted) {
    std::vector<Eigen::Vector3d> from, to;
    for (size_t i = 0; i < j.templ.NumVertices(); ++i) {
      from.push_back(j.templ.vertices[i].cast<double>());
      to.push_back(r.mesh.vertices[i].cast<double>());
    }
    const RigidPose pose = FitRigidPose(from, to);
    Json rotation = Json::array();
    for (int row = 0; row < 3; ++row)
      rotation.push_back({pose.R(row, 0), pose.R(row, 1), pose.R(row, 2)});
    figures["pose"] = {{"rotation", rotation},
                       {"translation_mm", {pose.t.x(), pose.t.y(), pose.t.z()}}};
  }
  return figures;
}

// recognize's stages and detect-warp's totals (each the sum of its stages and what lies
// between them), then this step's: the objects' stages summed, and the focal length's
// self-calibration (sampling, profile and first refinement; wall time, 0 with a calibration).
std::vector<std::pair<std::string, double>> Timings(const PhotoInputs& in,
                                                    const std::vector<Job>& jobs,
                                                    double photometric_load_ms, double focal_ms) {
  double recognize_ms = 0, warp_ms = 0, analytic_ms = 0, pose_ms = 0, refine_ms = 0;
  double photometric_ms = photometric_load_ms;
  for (const auto& [stage, ms] : in.hypotheses.timings_ms) recognize_ms += ms;
  for (const WarpResult& w : in.warps)
    if (const auto total = w.timings_ms.find("total"); total != w.timings_ms.end())
      warp_ms += total->second;
  for (const Job& j : jobs) {
    analytic_ms += j.result.analytic_ms;
    pose_ms += j.result.pose_ms;
    refine_ms += j.result.refine_ms;
    photometric_ms += j.result.photometric.ms;
  }
  return {{"recognize", recognize_ms},           {"detect_warp", warp_ms},
          {"reconstruct_analytic", analytic_ms}, {"reconstruct_pose", pose_ms},
          {"reconstruct_refine", refine_ms},     {"reconstruct_photometric", photometric_ms},
          {"reconstruct_focal", focal_ms}};
}

}  // namespace

void PhotoReconstructionOptions::Check() const {
  reconstruction.Check();
  if (deformation) deformation->Check("reconstruct --deformation");
  CheckOption(focal_samples == 0 || focal_samples >= 3, "PhotoReconstructionOptions",
              "focal_samples", "0 (no sampling) or at least 3", focal_samples);
  CheckOption(focal_profile_steps >= 0, "PhotoReconstructionOptions", "focal_profile_steps",
              "0 (no profile) or more", focal_profile_steps);
  CheckOption(max_focal_spread == 0 || max_focal_spread >= 1, "PhotoReconstructionOptions",
              "max_focal_spread", "0 (no rule) or a factor of at least 1", max_focal_spread);
}

PhotoInputs LoadPhotoInputs(const fs::path& dir) {
  PhotoInputs in;
  in.dir = dir;
  const fs::path hyp = dir / "hypotheses.json";
  if (!fs::exists(hyp)) Fail(hyp.string(), "", "missing; run recognize on the photo first");
  in.hypotheses = ReadHypothesesFile(hyp);
  for (const Hypothesis& h : in.hypotheses.hypotheses) {
    const fs::path warp = WarpPath(dir, h.name);
    if (!fs::exists(warp)) Fail(warp.string(), "", "missing; run detect-warp on the photo first");
    in.warps.push_back(ReadWarpFile(warp));
  }
  return in;
}

bool ResultUpToDate(const PhotoInputs& in, const fs::path& db) {
  RemoveDeadTemporaries(in.dir);  // a killed run's, also when the result is up to date
  const fs::path result = in.dir / kResultFile;
  std::error_code ec;
  if (!fs::exists(result, ec)) return false;
  const auto t = fs::last_write_time(result);
  if (t < fs::last_write_time(in.dir / "hypotheses.json") || t < fs::last_write_time(db))
    return false;
  for (const WarpResult& w : in.warps)
    if (t < fs::last_write_time(WarpPath(in.dir, w.name))) return false;
  return true;
}

PhotoReconstruction ReconstructPhoto(const PhotoInputs& in, const ObjectDatabase& db,
                                     const PhotoReconstructionOptions& o) {
  o.Check();
  PhotoReconstruction out;
  out.image = in.hypotheses.image;
  ImageResult& result = out.result;
  result.image = in.hypotheses.image.string();
  std::vector<Job> jobs;
  for (const WarpResult& w : in.warps) {
    if (w.status != WarpStatus::kAccepted) {
      result.rejected.push_back({w.name, "detect-warp: " + w.reason, Json::object()});
      continue;
    }
    const auto record = db.FindObject(w.name);
    if (!record) {
      result.rejected.push_back(
          {w.name, "object no longer in the database " + db.path().string(), Json::object()});
      continue;
    }
    Job job;
    job.warp = &w;
    job.record = *record;
    job.deformation = o.deformation.value_or(record->deformation);
    job.templ = db.LoadMesh(record->id, &job.face_metric);
    job.features = db.LoadFeatures(record->id);
    if (o.load_textures) job.texture = db.LoadTexture(record->id);
    jobs.push_back(std::move(job));
  }
  Camera camera = in.hypotheses.camera;
  // The photometric stage's photo (undistorted like the matches, read once for the photo)
  // and the textures of the objects it applies to.
  std::unique_ptr<PhotometricImage> photo;
  Stopwatch photometric_load;
  for (Job& j : jobs) {
    if (!o.reconstruction.refine || camera.IsDefault() ||
        !o.reconstruction.photometric.Applies(j.deformation.kind,
                                              static_cast<int>(j.warp->inliers.size())))
      continue;
    if (!j.texture) j.texture = db.LoadTexture(j.record.id);
    if (!j.texture) continue;
    if (!photo)
      photo = std::make_unique<PhotometricImage>(
          UndistortImage(camera, ReadImage(in.hypotheses.image, true)),
          o.reconstruction.photometric.photo_blur_px);
    j.photometry.photo = photo.get();
    j.photometry.px_per_mm = j.texture->px_per_mm;
    j.photometry.texture = DecodeImage(j.texture->data.data(), j.texture->data.size(), true,
                                       db.path().string() + ": texture of " + j.record.name);
    if (!o.load_textures) j.texture.reset();
  }
  const double photometric_load_ms = photo ? photometric_load.Ms() : 0.0;
  Stopwatch focal_clock;
  const std::string focal_note = EstimateFocalLength(jobs, camera, o, &result.focal_estimate);
  const double focal_ms = focal_clock.Ms();
  if (o.reconstruction.photometric.other_objects_occlude && jobs.size() > 1)
    ReconstructWithOccluders(jobs, camera, o.reconstruction);
  else
    ReconstructAll(jobs, camera, o.reconstruction);
  // The source changes only now: the second pass still reconstructs a photo without
  // calibration (IsDefault, so with uncalibrated_isometry_weight).
  if (!focal_note.empty()) camera.source = focal_note;
  result.camera = camera;
  result.timings_ms = Timings(in, jobs, photometric_load_ms, focal_ms);

  // Focal sets 8001 / 8002 at 26e5412: the objects of photos sampled within x/ 1.06 were all
  // under 2% (38 of 38), those of the others 22 of 45, whatever their confidence.
  const bool uncertain_focal = o.max_focal_spread > 0 && result.focal_estimate &&
                               result.focal_estimate->spread_factor > o.max_focal_spread;
  char uncertain_focal_note[128] = "";
  if (uncertain_focal)
    std::snprintf(uncertain_focal_note, sizeof(uncertain_focal_note),
                  "the focal length is uncertain: sampled within x/ %.3f, more than x/ %.3f",
                  result.focal_estimate->spread_factor, o.max_focal_spread);
  for (Job& j : jobs) {
    const Json figures = Figures(j, o.reconstruction.refine);
    if (!j.result.accepted) {
      result.rejected.push_back({j.warp->name, j.result.reason, figures});
      continue;
    }
    ResultObject obj;
    obj.name = j.warp->name;
    obj.kind = ToString(j.record.kind);
    obj.score = j.warp->score;
    obj.matches = j.warp->num_putative + j.warp->num_guided;  // both passes' candidates
    obj.inliers = static_cast<int>(j.warp->inliers.size());
    obj.mesh = j.warp->name + ".ply";
    obj.reprojection_rms_px = j.result.refine.reprojection_rms_px;
    obj.extra = figures;
    obj.extra["confidence"] = j.result.confidence.confidence;
    if (uncertain_focal) {
      j.result.confidence.doubtful = true;
      obj.extra["doubtful_because"] = uncertain_focal_note;
    }
    obj.extra["verdict"] = j.result.confidence.verdict();
    Json confidence_figures = Json::object();
    for (const auto& [name, value] : j.result.confidence_figures.values)
      confidence_figures[name] = value;
    obj.extra["confidence_figures"] = confidence_figures;
    result.objects.push_back(obj);
    out.objects.push_back({j.record, std::move(j.texture), std::move(j.result)});
  }
  return out;
}

void WritePhotoReconstruction(const fs::path& dir, const PhotoReconstruction& r, bool obj,
                              bool overlay) {
  std::map<std::string, TriMesh> meshes;
  std::vector<OverlayMesh> drawn;
  for (size_t i = 0; i < r.objects.size(); ++i) {
    const std::string& name = r.result.objects[i].name;
    meshes[name] = r.objects[i].reconstruction.mesh;
    if (overlay)
      drawn.push_back({name, r.objects[i].reconstruction.mesh,
                       r.objects[i].reconstruction.confidence.confidence});
  }
  const cv::Mat photo = overlay ? ReadImage(r.image, false) : cv::Mat();
  WriteResultFolder(dir, r.result, meshes, [&](const fs::path& folder) {
    if (overlay) {
      WriteImage(folder / "overlay.png", DrawOverlay(photo, r.result.camera, drawn));
    } else {
      std::error_code ignored;  // an earlier run's overlay would not show this result
      fs::remove(folder / "overlay.png", ignored);
    }
    if (!obj) return;
    for (size_t i = 0; i < r.objects.size(); ++i)
      WriteTexturedObj(folder, r.result.objects[i].name, r.objects[i].reconstruction.mesh,
                       r.objects[i].record, r.objects[i].texture);
  });
}

}  // namespace defrecon
