#include "sft/photometric.h"

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "util/option_check.h"

namespace defrecon {

struct PhotometricImage::Impl {
  cv::Mat image;  // CV_64F, continuous
  std::unique_ptr<ceres::Grid2D<double, 1>> grid;
  std::unique_ptr<ceres::BiCubicInterpolator<ceres::Grid2D<double, 1>>> interpolator;
};

namespace {

cv::Mat GreyFloat(const cv::Mat& image) {
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (image.channels() == 4) cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  cv::Mat out;
  grey.convertTo(out, CV_64F);
  return out;
}

// A face's normal, turned by `side` (+-1) so that the textured side's points to the camera.
template <typename T>
Eigen::Matrix<T, 3, 1> FaceNormal(const T* a, const T* b, const T* c, double side) {
  const Eigen::Matrix<T, 3, 1> e1(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
  const Eigen::Matrix<T, 3, 1> e2(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
  Eigen::Matrix<T, 3, 1> n = e1.cross(e2);
  const T norm = ceres::sqrt(n.squaredNorm() + T(1e-18));
  return n * (T(side) / norm);
}

// T_s (a0 + a . n) + bias - I(pi(X)), over intensity_sigma.
struct PhotometricCost {
  PhotometricCost(const TextureSample& s, double side, const Eigen::Matrix3d& K, double sigma,
                  const PhotometricImage::Impl& photo)
      : sample_(s), side_(side), K_(K), sigma_(sigma), photo_(photo) {}
  template <typename T>
  bool operator()(const T* x0, const T* x1, const T* x2, const T* shading, T* r) const {
    const Eigen::Vector3d& b = sample_.barycentric;
    T p[3];
    for (int c = 0; c < 3; ++c) p[c] = T(b[0]) * x0[c] + T(b[1]) * x1[c] + T(b[2]) * x2[c];
    if (p[2] <= T(1e-9)) p[2] = T(1e-9);
    const T u = T(K_(0, 0)) * p[0] / p[2] + T(K_(0, 1)) * p[1] / p[2] + T(K_(0, 2));
    const T v = T(K_(1, 1)) * p[1] / p[2] + T(K_(1, 2));
    T observed;
    photo_.interpolator->Evaluate(v, u, &observed);
    const Eigen::Matrix<T, 3, 1> n = FaceNormal(x0, x1, x2, side_);
    const T shade = shading[0] + shading[1] * n[0] + shading[2] * n[1] + shading[3] * n[2];
    r[0] = (T(sample_.intensity) * shade + shading[4] - observed) / T(sigma_);
    return true;
  }
  TextureSample sample_;
  double side_;
  Eigen::Matrix3d K_;
  double sigma_;
  const PhotometricImage::Impl& photo_;
};

// The light's part of the shading over its prior scale.
struct ShadingPrior {
  explicit ShadingPrior(double sigma) : sigma_(sigma) {}
  template <typename T>
  bool operator()(const T* shading, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = shading[1 + k] / T(sigma_);
    return true;
  }
  double sigma_;
};

Eigen::Vector3d Project(const Eigen::Matrix3d& K, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = K * p;
  return {q.x() / q.z(), q.y() / q.z(), p.z()};
}

// +1 when the faces the observations lie on mostly have their normals towards the camera.
double TexturedSide(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& shape,
                    const std::vector<MeshObservation>& observations) {
  double votes = 0;
  for (const MeshObservation& o : observations) {
    const auto& f = mesh.faces[o.face];
    const Eigen::Vector3d n = (shape[f[1]] - shape[f[0]]).cross(shape[f[2]] - shape[f[0]]);
    votes += n.dot(shape[f[0]]) < 0 ? 1 : -1;
  }
  return votes >= 0 ? 1.0 : -1.0;
}

// The nearest depth of `faces` of `shape` over the photo at 1/kDepthStep resolution, into
// `depth` (bw x bh, +inf where none).
constexpr int kDepthStep = 2;
template <typename Vertex>
void RasterizeDepth(const std::vector<Eigen::Vector3i>& faces, const std::vector<Vertex>& shape,
                    const Eigen::Matrix3d& K, int bw, int bh, std::vector<float>& depth) {
  for (const auto& f : faces) {
    Eigen::Vector3d p[3];
    bool in_front = true;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d X = shape[f[k]].template cast<double>();
      if (!(X.z() > 0)) in_front = false;
      p[k] = Project(K, X) / kDepthStep;
      p[k].z() = X.z();
    }
    if (!in_front) continue;
    const double area = (p[1].x() - p[0].x()) * (p[2].y() - p[0].y()) -
                        (p[2].x() - p[0].x()) * (p[1].y() - p[0].y());
    if (std::abs(area) < 1e-12) continue;
    const int x0 =
        std::max(0, static_cast<int>(std::floor(std::min({p[0].x(), p[1].x(), p[2].x()}))));
    const int x1 =
        std::min(bw - 1, static_cast<int>(std::ceil(std::max({p[0].x(), p[1].x(), p[2].x()}))));
    const int y0 =
        std::max(0, static_cast<int>(std::floor(std::min({p[0].y(), p[1].y(), p[2].y()}))));
    const int y1 =
        std::min(bh - 1, static_cast<int>(std::ceil(std::max({p[0].y(), p[1].y(), p[2].y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double w1 =
            ((x - p[0].x()) * (p[2].y() - p[0].y()) - (p[2].x() - p[0].x()) * (y - p[0].y())) /
            area;
        const double w2 =
            ((p[1].x() - p[0].x()) * (y - p[0].y()) - (x - p[0].x()) * (p[1].y() - p[0].y())) /
            area;
        const double w0 = 1 - w1 - w2;
        if (w0 < -0.01 || w1 < -0.01 || w2 < -0.01) continue;
        const float z = static_cast<float>(w0 * p[0].z() + w1 * p[1].z() + w2 * p[2].z());
        float& d = depth[static_cast<size_t>(y) * bw + x];
        d = std::min(d, z);
      }
  }
}

}  // namespace

void PhotometricOptions::Check() const {
  const char* where = "PhotometricOptions";
  CheckAtLeast(where, "weight", weight, 0);
  CheckPositive(where, "intensity_sigma", intensity_sigma);
  CheckPositive(where, "huber", huber);
  CheckAtLeast(where, "max_samples", max_samples, 1);
  CheckAtLeast(where, "photo_blur_px", photo_blur_px, 0);
  CheckAtLeast(where, "min_gradient", min_gradient, 0);
  CheckAtLeast(where, "max_iterations", max_iterations, 1);
  CheckAtLeast(where, "max_inliers", max_inliers, 0);
  CheckPositive(where, "shading_sigma", shading_sigma);
}

bool PhotometricOptions::Applies(DeformationKind kind, int inliers) const {
  if (kind == DeformationKind::kRigid) return false;
  if (kind == DeformationKind::kExtensible && extensible) return true;
  return enabled && inliers <= max_inliers;
}

PhotometricImage::PhotometricImage(const cv::Mat& grey, double blur_px)
    : impl_(std::make_unique<Impl>()) {
  cv::Mat f = GreyFloat(grey);
  if (blur_px > 0) cv::GaussianBlur(f, f, cv::Size(), blur_px);
  impl_->image = f.isContinuous() ? f : f.clone();
  impl_->grid = std::make_unique<ceres::Grid2D<double, 1>>(impl_->image.ptr<double>(), 0,
                                                           impl_->image.rows, 0, impl_->image.cols);
  impl_->interpolator =
      std::make_unique<ceres::BiCubicInterpolator<ceres::Grid2D<double, 1>>>(*impl_->grid);
}

PhotometricImage::~PhotometricImage() = default;
int PhotometricImage::width() const { return impl_->image.cols; }
int PhotometricImage::height() const { return impl_->image.rows; }

double ProjectedScale(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& shape,
                      const Eigen::Matrix3d& K) {
  std::vector<double> ratios;
  for (const auto& [a, b] : MeshEdges(mesh)) {
    const double length = (mesh.uv[a] - mesh.uv[b]).cast<double>().norm();
    if (!(length > 0) || !(shape[a].z() > 0) || !(shape[b].z() > 0)) continue;
    ratios.push_back((Project(K, shape[a]) - Project(K, shape[b])).head<2>().norm() / length);
  }
  if (ratios.empty()) return 0;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return ratios[ratios.size() / 2];
}

std::vector<TextureSample> SampleTexture(const TriMesh& mesh, const cv::Mat& texture,
                                         double px_per_mm, double photo_px_per_mm,
                                         const PhotometricOptions& options) {
  options.Check();
  std::vector<TextureSample> out;
  if (texture.empty() || !(px_per_mm > 0) || !(photo_px_per_mm > 0)) return out;
  // The texture at the photo's scale of the object (never enlarged), blurred like the photo.
  cv::Mat t = GreyFloat(texture);
  double scale = px_per_mm;
  if (photo_px_per_mm < px_per_mm) {
    const double f = photo_px_per_mm / px_per_mm;
    cv::resize(t, t, cv::Size(), f, f, cv::INTER_AREA);
    scale = px_per_mm * t.cols / texture.cols;
  }
  if (options.photo_blur_px > 0) cv::GaussianBlur(t, t, cv::Size(), options.photo_blur_px);
  cv::Mat gx, gy;
  cv::Sobel(t, gx, CV_64F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(t, gy, CV_64F, 0, 1, 3, 1.0 / 8);
  // Gradients per photo pixel: a texture pixel here is scale / photo_px_per_mm of them.
  const double to_photo = scale / photo_px_per_mm;
  const double cell_px =
      std::max(2.0, std::sqrt(static_cast<double>(t.cols) * t.rows / options.max_samples));
  const int nx = static_cast<int>(std::ceil(t.cols / cell_px));
  const int ny = static_cast<int>(std::ceil(t.rows / cell_px));
  const UvLocator locator(mesh, 1e-3);
  for (int cy = 0; cy < ny; ++cy) {
    for (int cx = 0; cx < nx; ++cx) {
      double best = options.min_gradient / to_photo;
      int bx = -1, by = -1;
      const int x1 = std::min(t.cols, static_cast<int>((cx + 1) * cell_px));
      const int y1 = std::min(t.rows, static_cast<int>((cy + 1) * cell_px));
      // The texture's outermost pixels are blurred with the outside: not sampled.
      for (int y = std::max(2, static_cast<int>(cy * cell_px)); y < std::min(y1, t.rows - 2); ++y)
        for (int x = std::max(2, static_cast<int>(cx * cell_px)); x < std::min(x1, t.cols - 2);
             ++x) {
          const double g = std::hypot(gx.at<double>(y, x), gy.at<double>(y, x));
          if (g > best) {
            best = g;
            bx = x;
            by = y;
          }
        }
      if (bx < 0) continue;
      const Eigen::Vector2f uv(static_cast<float>((bx + 0.5) / scale),
                               static_cast<float>((by + 0.5) / scale));
      const auto on_mesh = locator.Locate(uv);
      if (!on_mesh) continue;
      out.push_back({on_mesh->face, on_mesh->barycentric.cast<double>(), t.at<double>(by, bx)});
    }
  }
  return out;
}

std::vector<char> VisibleSamples(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& shape,
                                 const std::vector<TextureSample>& samples,
                                 const std::vector<MeshObservation>& observations,
                                 const Eigen::Matrix3d& K, int width, int height,
                                 const Occluders& occluders, int* occluded) {
  std::vector<char> visible(samples.size(), 0);
  if (occluded) *occluded = 0;
  if (shape.size() != mesh.NumVertices() || width <= 0 || height <= 0) return visible;
  const double side = TexturedSide(mesh, shape, observations);
  // The nearest depth over the photo (half resolution): of the shape's own faces, and apart
  // of the other surfaces'.
  const int bw = (width + kDepthStep - 1) / kDepthStep, bh = (height + kDepthStep - 1) / kDepthStep;
  std::vector<float> depth(static_cast<size_t>(bw) * bh, std::numeric_limits<float>::infinity());
  std::vector<float> others;
  RasterizeDepth(mesh.faces, shape, K, bw, bh, depth);
  if (!occluders.empty()) {
    others.assign(depth.size(), std::numeric_limits<float>::infinity());
    for (const TriMesh* o : occluders) RasterizeDepth(o->faces, o->vertices, K, bw, bh, others);
  }
  std::vector<char> facing(mesh.NumFaces(), 0);
  for (size_t fi = 0; fi < mesh.NumFaces(); ++fi) {
    const auto& f = mesh.faces[fi];
    const Eigen::Vector3d n =
        side * (shape[f[1]] - shape[f[0]]).cross(shape[f[2]] - shape[f[0]]).normalized();
    const Eigen::Vector3d centre = (shape[f[0]] + shape[f[1]] + shape[f[2]]) / 3;
    // Turned to the camera, by more than ~10 degrees off grazing.
    facing[fi] = -n.dot(centre.normalized()) > 0.17;
  }
  for (size_t i = 0; i < samples.size(); ++i) {
    const TextureSample& s = samples[i];
    if (!facing[s.face]) continue;
    const Eigen::Vector3d X = PointOn(mesh, shape, s.face, s.barycentric);
    if (!(X.z() > 0)) continue;
    const Eigen::Vector3d q = Project(K, X);
    constexpr double kMargin = 4;
    if (q.x() < kMargin || q.y() < kMargin || q.x() > width - 1 - kMargin ||
        q.y() > height - 1 - kMargin)
      continue;
    const int bx = std::clamp(static_cast<int>(std::lround(q.x() / kDepthStep)), 0, bw - 1);
    const int by = std::clamp(static_cast<int>(std::lround(q.y() / kDepthStep)), 0, bh - 1);
    const size_t cell = static_cast<size_t>(by) * bw + bx;
    // Hidden when another part lies in front by more than a few millimetres (1% of depth).
    const auto hidden_by = [&](float front) { return X.z() > front * 1.01 + 2.0; };
    if (hidden_by(depth[cell])) continue;
    if (!others.empty() && hidden_by(others[cell])) {
      if (occluded) ++*occluded;
      continue;
    }
    visible[i] = 1;
  }
  return visible;
}

void AddPhotometricEnergy(const TriMesh& mesh, std::vector<Eigen::Vector3d>& x,
                          const std::vector<TextureSample>& samples,
                          const std::vector<char>& visible, const PhotometricImage& photo,
                          const Eigen::Matrix3d& K, const PhotometricOptions& options,
                          double num_observations, std::vector<double>& shading,
                          ceres::Problem& problem) {
  options.Check();
  std::vector<size_t> used;
  for (size_t i = 0; i < samples.size(); ++i)
    if (i < visible.size() && visible[i]) used.push_back(i);
  shading.assign(5, 0.0);
  shading[0] = 1.0;
  if (static_cast<int>(used.size()) < kMinPhotometricSamples || options.weight <= 0) return;
  // The texture side faces the camera at the start (VisibleSamples kept only those faces):
  // the normals' sign follows from the first used face.
  const auto& f0 = mesh.faces[samples[used[0]].face];
  const double side =
      (x[f0[1]] - x[f0[0]]).cross(x[f0[2]] - x[f0[0]]).dot(x[f0[0]]) < 0 ? 1.0 : -1.0;
  // Shading and bias by linear least squares at x.
  Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> rhs = Eigen::Matrix<double, 5, 1>::Zero();
  for (size_t i : used) {
    const TextureSample& s = samples[i];
    const auto& f = mesh.faces[s.face];
    const Eigen::Vector3d n = FaceNormal(x[f[0]].data(), x[f[1]].data(), x[f[2]].data(), side);
    const Eigen::Vector3d q = Project(K, PointOn(mesh, x, s.face, s.barycentric));
    double observed;
    photo.impl().interpolator->Evaluate(q.y(), q.x(), &observed);
    Eigen::Matrix<double, 5, 1> row;
    row << s.intensity, s.intensity * n.x(), s.intensity * n.y(), s.intensity * n.z(), 1.0;
    A += row * row.transpose();
    rhs += row * observed;
  }
  // The light's part is held towards none (ShadingPrior): a sheet whose normals vary little
  // cannot tell it from the ambient part.
  A.diagonal().array() += 1e-6 * A.diagonal().mean();
  A.diagonal().segment<3>(1).array() += A(0, 0) / (options.shading_sigma * options.shading_sigma);
  const Eigen::Matrix<double, 5, 1> solved = A.ldlt().solve(rhs);
  if (solved.allFinite())
    for (int k = 0; k < 5; ++k) shading[k] = solved[k];
  problem.AddParameterBlock(shading.data(), 5);
  const double scale = options.weight * options.weight * num_observations / used.size();
  // As strong as the samples' own residuals of 1 sigma when |a| = shading_sigma.
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<ShadingPrior, 3, 5>(new ShadingPrior(options.shading_sigma)),
      new ceres::ScaledLoss(nullptr, scale * used.size(), ceres::TAKE_OWNERSHIP), shading.data());
  for (size_t i : used) {
    const TextureSample& s = samples[i];
    const auto& f = mesh.faces[s.face];
    auto* cost = new ceres::AutoDiffCostFunction<PhotometricCost, 1, 3, 3, 3, 5>(
        new PhotometricCost(s, side, K, options.intensity_sigma, photo.impl()));
    problem.AddResidualBlock(
        cost,
        new ceres::ScaledLoss(new ceres::HuberLoss(options.huber), scale, ceres::TAKE_OWNERSHIP),
        x[f[0]].data(), x[f[1]].data(), x[f[2]].data(), shading.data());
  }
}

}  // namespace defrecon
