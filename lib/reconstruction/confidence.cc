#include "reconstruction/confidence.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "geometry/rigid_pose.h"
#include "reconstruction/confidence_model_json.h"
#include "sft/refinement.h"
#include "util/error.h"
#include "util/statistics.h"

namespace defrecon {

namespace {

double TemplateDiagonal(const TriMesh& templ) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  for (const auto& v : templ.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return templ.vertices.empty() ? 0.0 : static_cast<double>((hi - lo).norm());
}

// Area of the convex hull of the inliers in the parameterization.
double InlierHullArea(const std::vector<WarpMatch>& inliers) {
  if (inliers.size() < 3) return 0;
  std::vector<cv::Point2f> points;
  for (const WarpMatch& m : inliers)
    points.emplace_back(static_cast<float>(m.uv.x()), static_cast<float>(m.uv.y()));
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  return cv::contourArea(hull);
}

// Diagonal in pixels of the shape's projection's bounding box.
double ProjectedDiagonalPx(const std::vector<Eigen::Vector3d>& shape, const Eigen::Matrix3d& K) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector2d hi = -lo;
  for (const auto& X : shape) {
    if (!(X.z() > 0)) continue;
    const Eigen::Vector3d p = K * X;
    const Eigen::Vector2d q = p.head<2>() / p.z();
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  return hi.x() >= lo.x() ? (hi - lo).norm() : 0.0;
}

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

}  // namespace

const std::vector<std::string>& ConfidenceFigureNames() {
  static const std::vector<std::string> names = {
      "log_inliers",            // more matches, better constrained
      "inlier_hull_fraction",   // of the template's area spanned by the inliers
      "supported_fraction",     // vertices with inliers near (the rest continued)
      "mean_support_distance",  // % of the diagonal from a vertex to its nearest inlier
      "max_support_distance", "reprojection_rms_px",
      "warp_residual_px",    // median inlier residual of the warp
      "analytic_deviation",  // final shape against the analytical start, % of the diagonal
      "bend",                // final shape against the template posed on it, % of diagonal
      "rigid_ratio",         // rigid start's reprojection RMS over the final one (capped)
      "isometry_rms_percent", "log_projected_size_px", "refine_converged",
      // Products and logs of the above, for a linear model: an unsupported part matters as
      // much as the sheet bends (it is continued from the template), residuals by ratios.
      "unsupported_bend",  // (1 - supported_fraction) * bend
      "unspanned_bend",    // (1 - inlier_hull_fraction) * bend
      "log_reprojection_rms", "log_isometry_rms", "log_analytic_deviation"};
  return names;
}

double ConfidenceFigures::Get(const std::string& name) const {
  for (const auto& [key, value] : values)
    if (key == name) return value;
  Fail("confidence figures", name, "not a figure of ConfidenceFigureNames()");
}

ConfidenceFigures ComputeConfidenceFigures(const ConfidenceInputs& in) {
  const TriMesh& templ = *in.templ;
  const std::vector<WarpMatch>& inliers = *in.inliers;
  const std::vector<Eigen::Vector3d>& shape = *in.final_shape;
  const double diagonal = std::max(TemplateDiagonal(templ), 1e-9);
  const double area = std::max(UvArea(templ), 1e-9);
  ConfidenceFigures out;
  out.support_distance_percent.resize(templ.NumVertices());
  double mean_distance = 0, max_distance = 0;
  for (size_t i = 0; i < templ.NumVertices(); ++i) {
    const Eigen::Vector2d v = templ.uv[i].cast<double>();
    double best = std::numeric_limits<double>::max();
    for (const WarpMatch& m : inliers) best = std::min(best, (m.uv - v).squaredNorm());
    const double d = inliers.empty() ? 100.0 : 100.0 * std::sqrt(best) / diagonal;
    out.support_distance_percent[i] = static_cast<float>(d);
    mean_distance += d;
    max_distance = std::max(max_distance, d);
  }
  if (templ.NumVertices()) mean_distance /= templ.NumVertices();
  std::vector<double> residuals;
  for (const WarpMatch& m : inliers) residuals.push_back(m.residual_px);
  // How far the shape is from the template posed rigidly on it: how much it bent.
  std::vector<Eigen::Vector3d> rest;
  for (const auto& v : templ.vertices) rest.push_back(v.cast<double>());
  const RigidPose pose = FitRigidPose(rest, shape);
  std::vector<Eigen::Vector3d> posed;
  for (const auto& v : rest) posed.push_back(pose.Apply(v));
  const double rigid_ratio =
      in.rigid_reprojection_rms_px < 0
          ? 20.0
          : std::min(20.0, in.rigid_reprojection_rms_px / std::max(in.reprojection_rms_px, 0.05));
  const std::vector<Eigen::Vector3d>& analytic =
      in.analytic && in.analytic->size() == shape.size() ? *in.analytic : shape;
  const double hull = std::min(1.0, InlierHullArea(inliers) / area);
  const double supported =
      templ.NumVertices() ? static_cast<double>(in.supported_vertices) / templ.NumVertices() : 0;
  const double analytic_deviation = 100 * RmsDistance(analytic, shape) / diagonal;
  const double bend = 100 * RmsDistance(posed, shape) / diagonal;
  out.values = {{"log_inliers", std::log(1.0 + inliers.size())},
                {"inlier_hull_fraction", hull},
                {"supported_fraction", supported},
                {"mean_support_distance", mean_distance},
                {"max_support_distance", max_distance},
                {"reprojection_rms_px", in.reprojection_rms_px},
                {"warp_residual_px", residuals.empty() ? 0.0 : Median(residuals)},
                {"analytic_deviation", analytic_deviation},
                {"bend", bend},
                {"rigid_ratio", rigid_ratio},
                {"isometry_rms_percent", 100 * in.isometry_rms},
                {"log_projected_size_px", std::log(1.0 + ProjectedDiagonalPx(shape, in.K))},
                {"refine_converged", in.refine_converged ? 1.0 : 0.0},
                {"unsupported_bend", (1 - supported) * bend},
                {"unspanned_bend", (1 - hull) * bend},
                {"log_reprojection_rms", std::log(in.reprojection_rms_px + 0.05)},
                {"log_isometry_rms", std::log(100 * in.isometry_rms + 0.05)},
                {"log_analytic_deviation", std::log(analytic_deviation + 0.05)}};
  return out;
}

ConfidenceModel ConfidenceModel::FromJson(const Json& j, const std::string& where) {
  ConfidenceModel m;
  const Json& features = RequireField(j, "features", where);
  if (!features.is_array() || features.empty())
    Fail(where, "features", "expected a non-empty array of figure names");
  const auto& known = ConfidenceFigureNames();
  for (size_t i = 0; i < features.size(); ++i) {
    const std::string field = "features[" + std::to_string(i) + "]";
    m.features.push_back(RequireString(features[i], where, field));
    if (std::find(known.begin(), known.end(), m.features.back()) == known.end())
      Fail(where, field, "'" + m.features.back() + "' is not a figure reconstruct computes");
  }
  auto numbers = [&](const char* key) {
    const Json& a = RequireField(j, key, where);
    if (!a.is_array() || a.size() != m.features.size())
      Fail(where, key,
           "expected " + std::to_string(m.features.size()) + " numbers, one per feature");
    std::vector<double> out;
    for (size_t i = 0; i < a.size(); ++i)
      out.push_back(RequireNumber(a[i], where, std::string(key) + "[" + std::to_string(i) + "]"));
    return out;
  };
  m.mean = numbers("mean");
  m.scale = numbers("scale");
  m.weights = numbers("weights");
  for (size_t i = 0; i < m.scale.size(); ++i)
    if (!(m.scale[i] > 0))
      Fail(where, "scale[" + std::to_string(i) + "]", "expected a positive number");
  m.bias = RequireNumber(RequireField(j, "bias", where), where, "bias");
  m.doubtful_below =
      RequireNumber(RequireField(j, "doubtful_below", where), where, "doubtful_below");
  if (!(m.doubtful_below >= 0 && m.doubtful_below <= 1))
    Fail(where, "doubtful_below", "expected a number in [0, 1]");
  m.vertex_distance_scale = RequireNumber(RequireField(j, "vertex_distance_scale", where), where,
                                          "vertex_distance_scale");
  if (!(m.vertex_distance_scale > 0))
    Fail(where, "vertex_distance_scale", "expected a positive number (% of the diagonal)");
  if (j.contains("provenance")) m.provenance = j["provenance"];
  return m;
}

Json ConfidenceModel::ToJson() const {
  return {{"features", features},
          {"mean", mean},
          {"scale", scale},
          {"weights", weights},
          {"bias", bias},
          {"doubtful_below", doubtful_below},
          {"vertex_distance_scale", vertex_distance_scale},
          {"provenance", provenance}};
}

const ConfidenceModel& ConfidenceModel::Calibrated() {
  static const ConfidenceModel model =
      FromJson(ParseJson(kConfidenceModelJson, "lib/reconstruction/confidence_model.json"),
               "lib/reconstruction/confidence_model.json");
  return model;
}

ObjectConfidence AssessConfidence(const ConfidenceFigures& figures, const ConfidenceModel& model) {
  double z = model.bias;
  for (size_t i = 0; i < model.features.size(); ++i)
    z += model.weights[i] * (figures.Get(model.features[i]) - model.mean[i]) / model.scale[i];
  ObjectConfidence out;
  out.confidence = Sigmoid(z);
  out.doubtful = out.confidence < model.doubtful_below;
  // A vertex is as good as its object, less the further it is from every match.
  out.vertex_quality.reserve(figures.support_distance_percent.size());
  for (float d : figures.support_distance_percent)
    out.vertex_quality.push_back(
        static_cast<float>(out.confidence * std::exp(-d / model.vertex_distance_scale)));
  return out;
}

}  // namespace defrecon
