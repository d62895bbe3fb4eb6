#include "results/evaluation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "util/error.h"
#include "util/statistics.h"

namespace defrecon {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Diagonal of the true surface's bounding box in its local frame (the template's size for a
// sheet: a flat W x H rectangle).
double TemplateDiagonal(const GtObject& truth) {
  if (truth.kind == "developable") return truth.surface.Diagonal();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  constexpr int kGrid = 50;
  const Eigen::Vector2d size = truth.surface.size_mm();
  for (int i = 0; i <= kGrid; ++i)
    for (int j = 0; j <= kGrid; ++j) {
      const Eigen::Vector3d p = truth.surface.Point({size.x() * i / kGrid, size.y() * j / kGrid});
      lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    }
  return (hi - lo).norm();
}

// Centroid error and rotation of the best rigid fit (Kabsch) of points x onto y.
void RigidErrors(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y,
                 ObjectError* e) {
  Eigen::Vector3d cx = Eigen::Vector3d::Zero(), cy = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < x.size(); ++i) cx += x[i], cy += y[i];
  cx /= static_cast<double>(x.size());
  cy /= static_cast<double>(y.size());
  e->centroid_error_percent = cy.norm() > 0 ? 100 * (cx - cy).norm() / cy.norm() : 0;
  if (x.size() < 3) return;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < x.size(); ++i) h += (x[i] - cx) * (y[i] - cy).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  const double cos_angle = std::clamp(0.5 * (r.trace() - 1), -1.0, 1.0);
  e->rotation_error_deg = std::acos(cos_angle) * 180.0 / kPi;
}

// Minimum of a function over [lo, hi] by golden section, for a unimodal one.
template <typename F>
double GoldenSection(F f, double lo, double hi, double tolerance) {
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
  double fa = f(a), fb = f(b);
  while (hi - lo > tolerance) {
    if (fa < fb) {
      hi = b, b = a, fb = fa;
      a = hi - g * (hi - lo);
      fa = f(a);
    } else {
      lo = a, a = b, fa = fb;
      b = lo + g * (hi - lo);
      fb = f(b);
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double Evaluation::precision() const {
  const int n = true_positives + false_positives;
  return n ? static_cast<double>(true_positives) / n : 1.0;
}
double Evaluation::recall() const {
  const int n = true_positives + false_negatives;
  return n ? static_cast<double>(true_positives) / n : 1.0;
}

ObjectError EvaluateMesh(const GtObject& truth, const TriMesh& mesh) {
  ObjectError e;
  e.name = truth.name;
  e.kind = truth.kind;
  e.vertices = static_cast<int>(mesh.NumVertices());
  e.diagonal_mm = TemplateDiagonal(truth);
  if (mesh.uv.size() != mesh.vertices.size() && truth.kind == "developable")
    Fail("", truth.name, "the mesh has no u v per vertex");
  std::vector<double> errors;
  std::vector<Eigen::Vector3d> xs, ys;  // evaluated vertices and their true points
  std::vector<float> qualities;         // theirs, when the mesh has them
  const bool quality = mesh.quality.size() == mesh.vertices.size();
  for (size_t i = 0; i < mesh.NumVertices(); ++i) {
    const Eigen::Vector3d x = mesh.vertices[i].cast<double>();
    if (truth.kind == "developable") {
      const Eigen::Vector2d uv = mesh.uv[i].cast<double>();
      if (!IsVisible(truth, uv)) continue;
      errors.push_back((x - TrueSurfacePoint(truth, uv)).norm());
      ys.push_back(TrueSurfacePoint(truth, uv));
    } else {
      const Eigen::Vector3d local = truth.pose.R.transpose() * (x - truth.pose.t);
      const Eigen::Vector2d uv = truth.surface.ClosestUv(local);
      if (!IsVisible(truth, uv)) continue;
      errors.push_back((truth.surface.Point(uv) - local).norm());
      ys.push_back(TrueSurfacePoint(truth, uv));
    }
    xs.push_back(x);
    if (quality) qualities.push_back(mesh.quality[i]);
  }
  if (quality && e.diagonal_mm > 0) {
    std::vector<double> q, minus_error;
    for (size_t i = 0; i < qualities.size(); ++i) {
      const float percent = static_cast<float>(100 * errors[i] / e.diagonal_mm);
      e.vertex_quality_error.emplace_back(qualities[i], percent);
      q.push_back(qualities[i]);
      minus_error.push_back(-percent);
    }
    e.quality_spearman = SpearmanCorrelation(q, minus_error);
  }
  e.visible_vertices = static_cast<int>(errors.size());
  if (errors.empty()) return e;
  double sum2 = 0;
  for (double d : errors) sum2 += d * d;
  e.rmse_mm = std::sqrt(sum2 / errors.size());
  // The scaled vertices are held to the same vertex set as the unscaled ones.
  if (truth.kind == "developable") {
    double xy = 0, xx = 0;
    for (size_t i = 0; i < xs.size(); ++i) xy += xs[i].dot(ys[i]), xx += xs[i].squaredNorm();
    e.scale = xx > 0 ? xy / xx : 1;
    double s2 = 0;
    for (size_t i = 0; i < xs.size(); ++i) s2 += (e.scale * xs[i] - ys[i]).squaredNorm();
    e.rmse_scale_aligned_mm = std::sqrt(s2 / xs.size());
  } else {
    const auto scaled_sum2 = [&](double s) {
      double d2 = 0;
      for (const Eigen::Vector3d& x : xs) d2 += std::pow(DistanceToTrueSurface(truth, s * x), 2);
      return d2;
    };
    e.scale = GoldenSection(scaled_sum2, 0.8, 1.25, 1e-5);
    const double at_best = scaled_sum2(e.scale);
    // Not unimodal after all (or the minimum at an end): never worse than as reconstructed.
    if (at_best > sum2) e.scale = 1;
    e.rmse_scale_aligned_mm = std::sqrt(std::min(at_best, sum2) / xs.size());
  }
  RigidErrors(xs, ys, &e);
  e.max_mm = *std::max_element(errors.begin(), errors.end());
  std::sort(errors.begin(), errors.end());
  const size_t n = errors.size();
  e.median_mm = n % 2 ? errors[n / 2] : 0.5 * (errors[n / 2 - 1] + errors[n / 2]);
  return e;
}

Evaluation EvaluateFolders(const fs::path& out, const fs::path& gt_root) {
  if (!fs::is_directory(gt_root)) Fail(gt_root.string(), "", "not a ground-truth folder");
  if (!fs::is_directory(out)) Fail(out.string(), "", "not a results folder");
  std::vector<fs::path> stems;
  for (const auto& entry : fs::directory_iterator(gt_root))
    if (entry.is_directory() && fs::exists(entry.path() / kGroundTruthFile))
      stems.push_back(entry.path());
  std::sort(stems.begin(), stems.end());
  if (stems.empty()) Fail(gt_root.string(), "", "no <stem>/ground_truth.json under it");
  Evaluation ev;
  for (const fs::path& gt_dir : stems) {
    const GroundTruth gt = ReadGroundTruth(gt_dir);
    const std::string stem = gt_dir.filename().string();
    const fs::path result_dir = out / stem;
    if (!fs::exists(result_dir / kResultFile))
      Fail((result_dir / kResultFile).string(), "", "no result for ground-truth photo " + stem);
    const ImageResult result = ReadResultFolder(result_dir);
    ImageEvaluation ie;
    ie.stem = stem;
    ie.timings_ms = result.timings_ms;
    for (const ResultObject& o : result.objects) {
      const GtObject* truth = gt.Find(o.name);
      if (!truth || !truth->in_database) {
        ++ie.false_positives;
        ie.spurious.push_back(o.name);
        continue;
      }
      if (truth->visible_fraction < kMinVisibleFraction) continue;  // neither way
      ++ie.true_positives;
      ObjectError err = EvaluateMesh(*truth, ReadResultMesh(result_dir, o));
      err.image = stem;
      if (o.extra.contains("confidence") && o.extra["confidence"].is_number())
        err.confidence = o.extra["confidence"].get<double>();
      if (o.extra.contains("verdict") && o.extra["verdict"].is_string())
        err.verdict = o.extra["verdict"].get<std::string>();
      ev.objects.push_back(err);
    }
    for (const GtObject& truth : gt.objects)
      if (truth.in_database && truth.visible_fraction >= kMinVisibleFraction &&
          !result.Find(truth.name)) {
        ++ie.false_negatives;
        ie.missed.push_back(truth.name);
      }
    ev.true_positives += ie.true_positives;
    ev.false_positives += ie.false_positives;
    ev.false_negatives += ie.false_negatives;
    for (const auto& [stage, ms] : ie.timings_ms) {
      auto it =
          std::find_if(ev.stages.begin(), ev.stages.end(),
                       [&name = stage](const Evaluation::StageTime& s) { return s.stage == name; });
      if (it == ev.stages.end()) it = ev.stages.insert(ev.stages.end(), {stage, 0, 0, 0});
      it->total_ms += ms;
      ++it->images;
    }
    ev.images.push_back(std::move(ie));
  }
  for (auto& s : ev.stages) s.mean_ms = s.total_ms / s.images;
  return ev;
}

ConfidenceEvaluation EvaluateConfidence(const Evaluation& e) {
  ConfidenceEvaluation c;
  std::vector<double> q, minus_error, per_object;
  for (const ObjectError& o : e.objects) {
    if (o.confidence < 0) continue;
    ++c.objects;
    const bool doubtful = o.verdict == "doubtful";
    const double rmse = o.rmse_percent();
    if (rmse > 2) {
      ++c.bad;
      c.bad_doubtful += doubtful;
    } else if (rmse >= 1) {
      ++c.fair;
      c.fair_doubtful += doubtful;
    } else {
      ++c.good;
      c.good_doubtful += doubtful;
    }
    for (const auto& [quality, error] : o.vertex_quality_error) {
      q.push_back(quality);
      minus_error.push_back(-error);
    }
    if (!o.vertex_quality_error.empty()) per_object.push_back(o.quality_spearman);
  }
  c.vertices = static_cast<int>(q.size());
  c.pooled_spearman = SpearmanCorrelation(q, minus_error);
  c.median_object_spearman = Median(per_object);
  return c;
}

Json EvaluationToJson(const Evaluation& e) {
  Json images = Json::array();
  for (const ImageEvaluation& i : e.images) {
    Json t = Json::object();
    for (const auto& [stage, ms] : i.timings_ms) t[stage] = ms;
    images.push_back({{"stem", i.stem},
                      {"true_positives", i.true_positives},
                      {"false_positives", i.false_positives},
                      {"false_negatives", i.false_negatives},
                      {"missed", i.missed},
                      {"spurious", i.spurious},
                      {"timings_ms", t}});
  }
  Json objects = Json::array();
  for (const ObjectError& o : e.objects)
    objects.push_back({{"image", o.image},
                       {"name", o.name},
                       {"kind", o.kind},
                       {"vertices", o.vertices},
                       {"visible_vertices", o.visible_vertices},
                       {"rmse_mm", o.rmse_mm},
                       {"median_mm", o.median_mm},
                       {"max_mm", o.max_mm},
                       {"diagonal_mm", o.diagonal_mm},
                       {"rmse_percent", o.rmse_percent()},
                       {"median_percent", o.median_percent()},
                       {"rmse_scale_aligned_mm", o.rmse_scale_aligned_mm},
                       {"rmse_scale_aligned_percent", o.rmse_scale_aligned_percent()},
                       {"scale", o.scale},
                       {"centroid_error_percent", o.centroid_error_percent},
                       {"rotation_error_deg", o.rotation_error_deg},
                       {"confidence", o.confidence},
                       {"verdict", o.verdict},
                       {"quality_spearman", o.quality_spearman}});
  Json stages = Json::array();
  for (const auto& s : e.stages)
    stages.push_back({{"stage", s.stage},
                      {"mean_ms", s.mean_ms},
                      {"total_ms", s.total_ms},
                      {"images", s.images}});
  const ConfidenceEvaluation c = EvaluateConfidence(e);
  const Json confidence = {{"objects", c.objects},
                           {"over_2_percent", c.bad},
                           {"over_2_percent_doubtful", c.bad_doubtful},
                           {"1_to_2_percent", c.fair},
                           {"1_to_2_percent_doubtful", c.fair_doubtful},
                           {"under_1_percent", c.good},
                           {"under_1_percent_doubtful", c.good_doubtful},
                           {"vertices", c.vertices},
                           {"quality_spearman_pooled", c.pooled_spearman},
                           {"quality_spearman_median_object", c.median_object_spearman}};
  return {{"detection",
           {{"true_positives", e.true_positives},
            {"false_positives", e.false_positives},
            {"false_negatives", e.false_negatives},
            {"precision", e.precision()},
            {"recall", e.recall()}}},
          {"objects", objects},
          {"images", images},
          {"confidence", confidence},
          {"timings_ms", stages}};
}

std::string EvaluationTable(const Evaluation& e) {
  std::string s;
  char line[512];
  std::snprintf(line, sizeof(line),
                "detection: %d true positives, %d false positives, %d missed; precision %.3f, "
                "recall %.3f\n\n",
                e.true_positives, e.false_positives, e.false_negatives, e.precision(), e.recall());
  s += line;
  // scaled_%: rmse after the best scale s*; centroid_%, rot_deg: the rigid pose's errors.
  std::snprintf(line, sizeof(line),
                "%-30s %-16s %-15s %8s %10s %10s %8s %8s %9s %7s %10s %8s %6s\n", "image", "object",
                "kind", "visible", "rmse_mm", "median_mm", "rmse_%", "median_%", "scaled_%", "s*",
                "centroid_%", "rot_deg", "conf");
  s += line;
  for (const ObjectError& o : e.objects) {
    std::snprintf(line, sizeof(line),
                  "%-30s %-16s %-15s %8d %10.3f %10.3f %8.3f %8.3f %9.3f %7.4f %10.3f %8.3f %6s\n",
                  o.image.c_str(), o.name.c_str(), o.kind.c_str(), o.visible_vertices, o.rmse_mm,
                  o.median_mm, o.rmse_percent(), o.median_percent(), o.rmse_scale_aligned_percent(),
                  o.scale, o.centroid_error_percent, o.rotation_error_deg,
                  o.confidence < 0 ? "-"
                                   : (std::to_string(std::lround(100 * o.confidence)) + "%" +
                                      (o.verdict == "doubtful" ? "?" : ""))
                                         .c_str());
    s += line;
  }
  if (const ConfidenceEvaluation c = EvaluateConfidence(e); c.objects > 0) {
    const auto share = [](int part, int whole) { return whole ? 100.0 * part / whole : 0.0; };
    std::snprintf(line, sizeof(line),
                  "\nconfidence (%d objects): marked doubtful: %d of %d over 2%% (%.0f%%), "
                  "%d of %d at 1-2%% (%.0f%%), %d of %d under 1%% (%.0f%%)\n",
                  c.objects, c.bad_doubtful, c.bad, share(c.bad_doubtful, c.bad), c.fair_doubtful,
                  c.fair, share(c.fair_doubtful, c.fair), c.good_doubtful, c.good,
                  share(c.good_doubtful, c.good));
    s += line;
    std::snprintf(line, sizeof(line),
                  "vertex quality against vertex error (Spearman, quality vs -error): %.3f over "
                  "%d vertices, median per object %.3f\n",
                  c.pooled_spearman, c.vertices, c.median_object_spearman);
    s += line;
  }
  for (const ImageEvaluation& i : e.images) {
    for (const std::string& m : i.missed) s += i.stem + ": missed " + m + "\n";
    for (const std::string& m : i.spurious) s += i.stem + ": false positive " + m + "\n";
  }
  if (!e.stages.empty()) {
    std::snprintf(line, sizeof(line), "\n%-24s %12s %12s %8s\n", "stage", "mean_ms", "total_ms",
                  "images");
    s += line;
    for (const auto& st : e.stages) {
      std::snprintf(line, sizeof(line), "%-24s %12.1f %12.1f %8d\n", st.stage.c_str(), st.mean_ms,
                    st.total_ms, st.images);
      s += line;
    }
  }
  return s;
}

std::map<std::pair<std::string, std::string>, EvaluatedError> ReadEvaluationErrors(
    const std::filesystem::path& file) {
  const Json j = ReadJsonFile(file);
  const std::string where = file.string();
  if (!j.is_object()) Fail(where, "", "expected the JSON object of 'evaluate --write-json'");
  const Json& objects = RequireField(j, "objects", where);
  if (!objects.is_array()) Fail(where, "objects", "expected an array");
  std::map<std::pair<std::string, std::string>, EvaluatedError> errors;
  for (size_t i = 0; i < objects.size(); ++i) {
    const Json& o = objects[i];
    const std::string w = where + ": objects[" + std::to_string(i) + "]";
    if (!o.is_object()) Fail(w, "", "expected an object");
    const auto number = [&](const char* key) {
      return RequireNumber(RequireField(o, key, w), w, key);
    };
    const std::string image = RequireString(RequireField(o, "image", w), w, "image");
    const std::string name = RequireString(RequireField(o, "name", w), w, "name");
    errors[{image, name}] = {number("rmse_mm"), number("rmse_percent"), number("median_percent"),
                             number("rmse_scale_aligned_percent")};
  }
  return errors;
}

}  // namespace defrecon
