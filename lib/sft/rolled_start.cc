#include "sft/rolled_start.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "util/option_check.h"

namespace defrecon {

namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Matx33d ToCv(const Eigen::Matrix3d& K) {
  cv::Matx33d k;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) k(r, c) = K(r, c);
  return k;
}

// x moved by the pose (rvec, tvec); false when part of it lands behind the camera.
bool ApplyPose(const cv::Mat& rvec, const cv::Mat& tvec, std::vector<Eigen::Vector3d>& x) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  for (Eigen::Vector3d& v : x) {
    const cv::Vec3d p = R * cv::Vec3d(v.x(), v.y(), v.z()) + cv::Vec3d(tvec);
    if (!(p[2] > 0)) return false;
    v = {p[0], p[1], p[2]};
  }
  return true;
}

// The observations' template points on the shape x and their pixels, for OpenCV's PnP.
void Correspondences(const TriMesh& templ, const std::vector<Eigen::Vector3d>& x,
                     const std::vector<MeshObservation>& observations,
                     std::vector<cv::Point3d>& object, std::vector<cv::Point2d>& image) {
  object.clear();
  image.clear();
  for (const MeshObservation& o : observations) {
    const Eigen::Vector3d p = PointOn(templ, x, o);
    object.emplace_back(p.x(), p.y(), p.z());
    image.emplace_back(o.pixel.x(), o.pixel.y());
  }
}

struct Hypothesis {
  double direction_rad = 0, bend_rad = 0, capped_rms_px = 0;
  cv::Mat rvec, tvec;
};

}  // namespace

std::vector<Eigen::Vector3d> PoseTemplate(const SftInput& input, bool refine) {
  constexpr int kMinPoints = 6;
  if (static_cast<int>(input.observations.size()) < kMinPoints) return {};
  std::vector<Eigen::Vector3d> T;
  for (const Eigen::Vector3f& v : input.templ.vertices) T.push_back(v.cast<double>());
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  Correspondences(input.templ, T, input.observations, object, image);
  const cv::Matx33d k = ToCv(input.K);
  cv::Mat rvec, tvec;
  std::vector<int> agree;
  if (!cv::solvePnPRansac(object, image, k, cv::noArray(), rvec, tvec, false, 200,
                          input.inlier_threshold_px, 0.999, agree, cv::SOLVEPNP_AP3P) ||
      static_cast<int>(agree.size()) < kMinPoints)
    return {};
  if (refine) {
    std::vector<cv::Point3d> object_in;
    std::vector<cv::Point2d> image_in;
    for (int i : agree) {
      object_in.push_back(object[static_cast<size_t>(i)]);
      image_in.push_back(image[static_cast<size_t>(i)]);
    }
    cv::solvePnPRefineLM(object_in, image_in, k, cv::noArray(), rvec, tvec);
  }
  if (!ApplyPose(rvec, tvec, T)) return {};
  return T;
}

std::vector<Eigen::Vector3d> RollTemplate(const TriMesh& templ, double direction_rad,
                                          double bend_rad) {
  const Eigen::Vector2d d(std::cos(direction_rad), std::sin(direction_rad)), e(-d.y(), d.x());
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2f& uv : templ.uv) centre += uv.cast<double>();
  centre /= std::max<size_t>(templ.NumVertices(), 1);
  double low = 0, high = 0;
  for (const Eigen::Vector2f& uv : templ.uv) {
    const double s = (uv.cast<double>() - centre).dot(d);
    low = std::min(low, s);
    high = std::max(high, s);
  }
  const double curvature = high > low ? bend_rad / (high - low) : 0.0;
  std::vector<Eigen::Vector3d> x;
  x.reserve(templ.NumVertices());
  for (const Eigen::Vector2f& uv : templ.uv) {
    const Eigen::Vector2d p = uv.cast<double>() - centre;
    const double s = p.dot(d), t = p.dot(e);
    if (std::abs(curvature * (high - low)) < 1e-9) {
      x.emplace_back(uv.x(), uv.y(), 0.0);
      continue;
    }
    // The arc of length s on the circle of radius 1 / curvature tangent to P at the centre.
    const Eigen::Vector2d in_plane = centre + t * e + d * (std::sin(curvature * s) / curvature);
    x.emplace_back(in_plane.x(), in_plane.y(), (1 - std::cos(curvature * s)) / curvature);
  }
  return x;
}

void RollSearchOptions::Check() const {
  const char* where = "RollSearchOptions";
  CheckAtLeast(where, "directions", directions, 1);
  for (double b : bends_deg) CheckInRange(where, "bends_deg", b, 0, 360);
  CheckAtLeast(where, "sampled_observations", sampled_observations, 6);
  CheckAtLeast(where, "refined_hypotheses", refined_hypotheses, 1);
}

RolledPose PoseRolledTemplate(const SftInput& input, const RollSearchOptions& options) {
  options.Check();
  constexpr size_t kMinObservations = 8;
  RolledPose best;
  const std::vector<MeshObservation>& all = input.observations;
  if (all.size() < kMinObservations) return best;
  const cv::Matx33d k = ToCv(input.K);
  std::vector<MeshObservation> sample;
  const size_t n = std::min(all.size(), static_cast<size_t>(options.sampled_observations));
  for (size_t i = 0; i < n; ++i) sample.push_back(all[i * all.size() / n]);
  // Every roll posed by EPnP on the sample (a rolled sheet is not planar) and scored there.
  std::vector<Hypothesis> hypotheses;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (int i = 0; i < options.directions; ++i) {
    for (double bend_deg : options.bends_deg) {
      for (double sign : {-1.0, 1.0}) {
        Hypothesis h;
        h.direction_rad = kPi * i / options.directions;
        h.bend_rad = sign * bend_deg * kPi / 180;
        std::vector<Eigen::Vector3d> x = RollTemplate(input.templ, h.direction_rad, h.bend_rad);
        Correspondences(input.templ, x, sample, object, image);
        if (!cv::solvePnP(object, image, k, cv::noArray(), h.rvec, h.tvec, false,
                          cv::SOLVEPNP_EPNP) ||
            !ApplyPose(h.rvec, h.tvec, x))
          continue;
        h.capped_rms_px =
            ReprojectionRms(input.templ, x, sample, input.K, input.inlier_threshold_px);
        hypotheses.push_back(h);
      }
    }
  }
  // The best few refined on every observation (Levenberg-Marquardt), scored again on all.
  std::stable_sort(
      hypotheses.begin(), hypotheses.end(),
      [](const Hypothesis& a, const Hypothesis& b) { return a.capped_rms_px < b.capped_rms_px; });
  double best_rms = std::numeric_limits<double>::infinity();
  const size_t refined =
      std::min(hypotheses.size(), static_cast<size_t>(options.refined_hypotheses));
  for (size_t i = 0; i < refined; ++i) {
    Hypothesis& h = hypotheses[i];
    std::vector<Eigen::Vector3d> x = RollTemplate(input.templ, h.direction_rad, h.bend_rad);
    Correspondences(input.templ, x, all, object, image);
    cv::solvePnPRefineLM(object, image, k, cv::noArray(), h.rvec, h.tvec);
    if (!ApplyPose(h.rvec, h.tvec, x)) continue;
    const double rms = ReprojectionRms(input.templ, x, all, input.K, input.inlier_threshold_px);
    if (rms < best_rms) {
      best_rms = rms;
      best.vertices = std::move(x);
      best.direction_deg = h.direction_rad * 180 / kPi;
      best.bend_deg = h.bend_rad * 180 / kPi;
      best.capped_rms_px = rms;
    }
  }
  return best;
}

}  // namespace defrecon
