#include "sft/rolled_start.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <type_traits>

#include "sft/projection_residual.h"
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

// The centroid of P, about which the sheet is rolled.
Eigen::Vector2d Centre(const TriMesh& templ) {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2f& uv : templ.uv) centre += uv.cast<double>();
  return centre / std::max<size_t>(templ.NumVertices(), 1);
}

// At most n of the observations, evenly spread over the list.
std::vector<MeshObservation> Spread(const std::vector<MeshObservation>& all, int n) {
  const size_t m = std::min(all.size(), static_cast<size_t>(n));
  std::vector<MeshObservation> out;
  out.reserve(m);
  for (size_t i = 0; i < m; ++i) out.push_back(all[i * all.size() / m]);
  return out;
}

// The point p of P (relative to the centre) on the generalised cylinder bent about axes
// across `direction` with curvature k0 + k1 s along it (s: the arc length from the centre):
// the arc (cos phi, sin phi), phi = k0 s + k1 s^2 / 2, integrated by 8-point Gauss-Legendre
// (exact to 1e-9 of the length for the bends searched, half a turn on either side).
template <typename T>
void RollPoint(const Eigen::Vector2d& p, const T& direction, const T& k0, const T& k1, T out[3]) {
  static constexpr double kNode[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                      -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                      0.7966664774136267,  0.9602898564975363};
  static constexpr double kWeight[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                        0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                        0.2223810344533745, 0.1012285362903763};
  using std::cos;
  using std::sin;
  const T c = cos(direction), sn = sin(direction);
  const T s = T(p.x()) * c + T(p.y()) * sn, t = T(p.y()) * c - T(p.x()) * sn;
  T along = T(0), up = T(0);
  if constexpr (std::is_same_v<T, double>) {
    // A cylinder (every roll of the grid) in closed form: the quadrature's 16 sines and
    // cosines a point, over every vertex of every roll, were most of the grid search
    // (bench_reconstruct, the grid timed apart at c2e56d6: 8.1 ms, 5.1 ms in closed form).
    if (k1 == 0) {
      const double phi = k0 * s, half = std::sin(0.5 * phi);
      along = std::abs(phi) > 1e-6 ? std::sin(phi) / k0 : s;
      up = std::abs(phi) > 1e-6 ? 2 * half * half / k0 : 0.5 * phi * s;
      out[0] = along * c - t * sn;
      out[1] = along * sn + t * c;
      out[2] = up;
      return;
    }
  }
  for (int i = 0; i < 8; ++i) {
    const T sigma = s * (0.5 * (kNode[i] + 1));
    const T phi = k0 * sigma + 0.5 * k1 * sigma * sigma;
    along += kWeight[i] * cos(phi);
    up += kWeight[i] * sin(phi);
  }
  along *= 0.5 * s;
  up *= 0.5 * s;
  out[0] = along * c - t * sn;
  out[1] = along * sn + t * c;
  out[2] = up;
}

// Reprojection of a template point on the rolled sheet posed by (angle-axis, translation).
struct RolledReprojection {
  RolledReprojection(const Eigen::Vector2d& p, const Eigen::Vector2d& centre,
                     const Eigen::Vector2d& pixel, const Eigen::Matrix3d& K)
      : p_(p), centre_(centre), pixel_(pixel), K_(K) {}
  template <typename T>
  bool operator()(const T* roll, const T* pose, T* r) const {
    T local[3], camera[3];
    RollPoint(p_, roll[0], roll[1], roll[2], local);
    local[0] += T(centre_.x());
    local[1] += T(centre_.y());
    ceres::AngleAxisRotatePoint(pose, local, camera);
    for (int k = 0; k < 3; ++k) camera[k] += pose[3 + k];
    const T one(1.0);
    ProjectionResidual(K_, pixel_, &one, camera, r);
    return true;
  }
  Eigen::Vector2d p_, centre_, pixel_;
  Eigen::Matrix3d K_;
};

struct Hypothesis {
  double direction_rad = 0, bend_rad = 0, capped_rms_px = 0;
  cv::Mat rvec, tvec;
};

}  // namespace

std::vector<Eigen::Vector3d> PoseTemplate(const SftInput& input, bool refine) {
  constexpr int kMinPoints = 6;
  if (static_cast<int>(input.observations.size()) < kMinPoints) return {};
  std::vector<Eigen::Vector3d> T = VertexPositions(input.templ);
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

namespace {

// The extent of P along `direction` about the centre: [low, high].
std::pair<double, double> Extent(const TriMesh& templ, const Eigen::Vector2d& centre,
                                 double direction_rad) {
  const Eigen::Vector2d d(std::cos(direction_rad), std::sin(direction_rad));
  double low = 0, high = 0;
  for (const Eigen::Vector2f& uv : templ.uv) {
    const double s = (uv.cast<double>() - centre).dot(d);
    low = std::min(low, s);
    high = std::max(high, s);
  }
  return {low, high};
}

std::vector<Eigen::Vector3d> Roll(const TriMesh& templ, const Eigen::Vector2d& centre,
                                  const double roll[3]) {
  std::vector<Eigen::Vector3d> x;
  x.reserve(templ.NumVertices());
  for (const Eigen::Vector2f& uv : templ.uv) {
    double p[3];
    RollPoint(uv.cast<double>() - centre, roll[0], roll[1], roll[2], p);
    x.emplace_back(p[0] + centre.x(), p[1] + centre.y(), p[2]);
  }
  return x;
}

}  // namespace

std::vector<Eigen::Vector3d> RollTemplate(const TriMesh& templ, double direction_rad,
                                          double bend_rad) {
  const Eigen::Vector2d centre = Centre(templ);
  const auto [low, high] = Extent(templ, centre, direction_rad);
  const double roll[3] = {direction_rad, high > low ? bend_rad / (high - low) : 0.0, 0.0};
  return Roll(templ, centre, roll);
}

void RollSearchOptions::Check() const {
  const char* where = "RollSearchOptions";
  CheckAtLeast(where, "directions", directions, 1);
  for (double b : bends_deg) CheckInRange(where, "bends_deg", b, 0, 360);
  CheckAtLeast(where, "sampled_observations", sampled_observations, 6);
  CheckAtLeast(where, "refined_hypotheses", refined_hypotheses, 1);
  CheckAtLeast(where, "fitted_observations", fitted_observations, 6);
  CheckAtLeast(where, "fit_iterations", fit_iterations, 0);
}

namespace {

// A roll of the grid fitted continuously: bending direction, curvature and its slope along
// the direction, and pose, by Levenberg-Marquardt on the reprojection of `fitted` (some of
// the observations); it replaces `best` when it reprojects all of them better.
void FitRoll(const SftInput& input, const Hypothesis& h, const std::vector<MeshObservation>& fitted,
             const RollSearchOptions& options, RolledPose& best) {
  const TriMesh& templ = input.templ;
  const Eigen::Vector2d centre = Centre(templ);
  const auto [low, high] = Extent(templ, centre, h.direction_rad);
  if (!(high > low)) return;
  double roll[3] = {h.direction_rad, h.bend_rad / (high - low), 0.0};
  double pose[6];
  for (int i = 0; i < 3; ++i) {
    pose[i] = h.rvec.at<double>(i);
    pose[3 + i] = h.tvec.at<double>(i);
  }
  ceres::Problem problem;
  const std::vector<MeshObservation>& all = input.observations;
  for (const MeshObservation& o : fitted) {
    const auto& f = templ.faces[o.face];
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();
    for (int c = 0; c < 3; ++c) uv += o.barycentric[c] * templ.uv[f[c]].cast<double>();
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RolledReprojection, 2, 3, 6>(
                                 new RolledReprojection(uv - centre, centre, o.pixel, input.K)),
                             new ceres::HuberLoss(2.0), roll, pose);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.fit_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  std::vector<Eigen::Vector3d> x = Roll(templ, centre, roll);
  // Ceres' angle-axis is OpenCV's Rodrigues vector.
  if (!ApplyPose(cv::Mat(3, 1, CV_64F, pose), cv::Mat(3, 1, CV_64F, pose + 3), x)) return;
  const double rms = ReprojectionRms(templ, x, all, input.K, input.inlier_threshold_px);
  if (!(rms < best.capped_rms_px)) return;
  const auto [new_low, new_high] = Extent(templ, centre, roll[0]);
  best.vertices = std::move(x);
  best.direction_deg = roll[0] * 180 / kPi;
  // The total bend: phi(high) - phi(low).
  best.bend_deg =
      (roll[1] * (new_high - new_low) + 0.5 * roll[2] * (new_high * new_high - new_low * new_low)) *
      180 / kPi;
  best.capped_rms_px = rms;
}

}  // namespace

RolledPose PoseRolledTemplate(const SftInput& input, const RollSearchOptions& options) {
  options.Check();
  constexpr size_t kMinObservations = 8;
  RolledPose best;
  const std::vector<MeshObservation>& all = input.observations;
  if (all.size() < kMinObservations) return best;
  const cv::Matx33d k = ToCv(input.K);
  const std::vector<MeshObservation> sample = Spread(all, options.sampled_observations);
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
  std::stable_sort(
      hypotheses.begin(), hypotheses.end(),
      [](const Hypothesis& a, const Hypothesis& b) { return a.capped_rms_px < b.capped_rms_px; });
  // The best few refined on every observation (pose by Levenberg-Marquardt, then the roll
  // fitted with it), scored again on all.
  const size_t refined =
      std::min(hypotheses.size(), static_cast<size_t>(options.refined_hypotheses));
  best.capped_rms_px = std::numeric_limits<double>::infinity();
  // Fitted, the pose is refined with the roll on the fit's observations, those enough here.
  const bool fit = options.fit_iterations > 0;
  const std::vector<MeshObservation> fitted =
      fit ? Spread(all, options.fitted_observations) : std::vector<MeshObservation>();
  const std::vector<MeshObservation>& refine_sample = fit ? fitted : all;
  for (size_t i = 0; i < refined; ++i) {
    Hypothesis& h = hypotheses[i];
    std::vector<Eigen::Vector3d> x = RollTemplate(input.templ, h.direction_rad, h.bend_rad);
    Correspondences(input.templ, x, refine_sample, object, image);
    cv::solvePnPRefineLM(object, image, k, cv::noArray(), h.rvec, h.tvec);
    if (!ApplyPose(h.rvec, h.tvec, x)) continue;
    const double rms = ReprojectionRms(input.templ, x, all, input.K, input.inlier_threshold_px);
    if (rms < best.capped_rms_px) {
      best.vertices = std::move(x);
      best.direction_deg = h.direction_rad * 180 / kPi;
      best.bend_deg = h.bend_rad * 180 / kPi;
      best.capped_rms_px = rms;
    }
    if (fit) FitRoll(input, h, fitted, options, best);
  }
  if (best.vertices.empty()) best.capped_rms_px = 0;
  return best;
}

}  // namespace defrecon
