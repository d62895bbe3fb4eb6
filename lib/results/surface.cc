#include "results/surface.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "util/error.h"

namespace defrecon {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kCurveNodes = 512;  // table nodes on each side of the centre

// 8-point Gauss-Legendre on [-1, 1]: exact for polynomials of degree 15, so the integral of
// (cos, sin) of a polynomial angle over a short table step is exact to rounding.
constexpr double kGaussX[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                               0.9602898564975363};
constexpr double kGaussW[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                               0.1012285362903763};

}  // namespace

Eigen::Matrix3d RotationFromEulerDeg(const Eigen::Vector3d& xyz_deg) {
  const Eigen::Vector3d r = xyz_deg * kPi / 180.0;
  return (Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

PlaneMap PlaneMap::Stretch(const Eigen::Vector2d& scale, double direction_deg) {
  if (!(scale.minCoeff() > 0)) Fail("", "plane_map.scale", "expected factors > 0");
  PlaneMap m;
  m.type = Type::kStretch;
  m.scale = scale;
  m.direction_deg = direction_deg;
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(direction_deg * kPi / 180.0).toRotationMatrix();
  m.linear = r * scale.asDiagonal() * r.transpose();
  return m;
}

PlaneMap PlaneMap::Conformal(const Eigen::Vector2d& size_mm, double scale_change,
                             double direction_deg) {
  // c < 1 keeps Re f' > 0 over the sheet's disk, so f is one to one on the (convex) sheet.
  if (!(scale_change >= 0 && scale_change < 1))
    Fail("", "plane_map.scale_change", "expected 0 <= c < 1");
  PlaneMap m;
  m.type = Type::kConformal;
  m.scale_change = scale_change;
  m.direction_deg = direction_deg;
  const double a = direction_deg * kPi / 180.0;
  m.k_per_mm = scale_change / size_mm.norm() * Eigen::Vector2d(std::cos(a), -std::sin(a));
  return m;
}

Eigen::Vector2d PlaneMap::Apply(const Eigen::Vector2d& p) const {
  switch (type) {
    case Type::kNone:
      return p;
    case Type::kStretch:
      return linear * p;
    case Type::kConformal: {
      const double re = p.x() * p.x() - p.y() * p.y(), im = 2 * p.x() * p.y();  // z^2
      return {p.x() + k_per_mm.x() * re - k_per_mm.y() * im,
              p.y() + k_per_mm.x() * im + k_per_mm.y() * re};
    }
  }
  return p;
}

Eigen::Matrix2d PlaneMap::Jacobian(const Eigen::Vector2d& p) const {
  switch (type) {
    case Type::kNone:
      return Eigen::Matrix2d::Identity();
    case Type::kStretch:
      return linear;
    case Type::kConformal: {
      // f'(z) = 1 + 2 k z = a + i b acts as the scaled rotation [a -b; b a].
      const double a = 1 + 2 * (k_per_mm.x() * p.x() - k_per_mm.y() * p.y());
      const double b = 2 * (k_per_mm.x() * p.y() + k_per_mm.y() * p.x());
      return (Eigen::Matrix2d() << a, -b, b, a).finished();
    }
  }
  return Eigen::Matrix2d::Identity();
}

SurfaceModel SurfaceModel::Cylinder(const Eigen::Vector2d& size_mm, double direction_deg,
                                    std::vector<double> curvature_per_mm, PlaneMap plane_map) {
  if (!(size_mm.x() > 0 && size_mm.y() > 0)) Fail("", "size_mm", "expected W, H > 0");
  SurfaceModel m;
  m.type_ = Type::kGeneralisedCylinder;
  m.size_ = size_mm;
  m.direction_deg_ = direction_deg;
  m.curvature_ = std::move(curvature_per_mm);
  m.plane_ = plane_map;
  const double a = direction_deg * kPi / 180.0;
  m.d_ = {std::cos(a), std::sin(a)};
  m.e_ = {-std::sin(a), std::cos(a)};
  const Eigen::Vector2d half = 0.5 * size_mm;
  if (m.plane_.type == PlaneMap::Type::kNone) {
    m.half_length_ = std::abs(m.d_.x()) * half.x() + std::abs(m.d_.y()) * half.y();
  } else {
    // Along the mapped boundary: the corners for a stretch, close to the extremes (which may
    // lie between corners) for a conformal map; beyond, Curve() integrates past the table.
    constexpr int kSteps = 256;
    m.half_length_ = 0;
    for (int i = 0; i <= kSteps; ++i) {
      const double t = -1.0 + 2.0 * i / kSteps;
      for (const Eigen::Vector2d& p :
           {Eigen::Vector2d(t * half.x(), -half.y()), Eigen::Vector2d(t * half.x(), half.y()),
            Eigen::Vector2d(-half.x(), t * half.y()), Eigen::Vector2d(half.x(), t * half.y())})
        m.half_length_ = std::max(m.half_length_, std::abs(m.plane_.Apply(p).dot(m.d_)));
    }
  }
  m.BuildCurveTable();
  return m;
}

SurfaceModel SurfaceModel::Heightfield(const Eigen::Vector2d& size_mm,
                                       std::vector<GaussianBump> bumps) {
  if (!(size_mm.x() > 0 && size_mm.y() > 0)) Fail("", "size_mm", "expected W, H > 0");
  for (const GaussianBump& b : bumps)
    if (!(b.sigma_mm > 0)) Fail("", "bumps.sigma_mm", "expected > 0");
  SurfaceModel m;
  m.type_ = Type::kHeightfield;
  m.size_ = size_mm;
  m.bumps_ = std::move(bumps);
  return m;
}

double SurfaceModel::Angle(double s) const {
  // phi(s) = integral of k from 0 to s = L sum_i c_i (s/L)^(i+1) / (i+1).
  const double x = s / half_length_;
  double phi = 0, power = x;
  for (size_t i = 0; i < curvature_.size(); ++i) {
    phi += curvature_[i] * power / static_cast<double>(i + 1);
    power *= x;
  }
  return phi * half_length_;
}

void SurfaceModel::BuildCurveTable() {
  nodes_ = kCurveNodes;
  step_ = half_length_ / nodes_;
  table_.assign(2 * nodes_ + 1, Eigen::Vector2d::Zero());
  auto integrate = [&](double a, double b) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
    for (int k = 0; k < 4; ++k)
      for (double sign : {-1.0, 1.0}) {
        const double phi = Angle(mid + sign * half * kGaussX[k]);
        sum += kGaussW[k] * Eigen::Vector2d(std::cos(phi), std::sin(phi));
      }
    return Eigen::Vector2d(sum * half);
  };
  for (int j = 1; j <= nodes_; ++j) {
    table_[nodes_ + j] = table_[nodes_ + j - 1] + integrate((j - 1) * step_, j * step_);
    table_[nodes_ - j] = table_[nodes_ - j + 1] + integrate(-(j - 1) * step_, -j * step_);
  }
}

Eigen::Vector2d SurfaceModel::Curve(double s) const {
  int j = static_cast<int>(s / step_);  // towards zero
  j = std::clamp(j, -nodes_, nodes_);
  const double a = j * step_;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  const double mid = 0.5 * (a + s), half = 0.5 * (s - a);
  for (int k = 0; k < 4; ++k)
    for (double sign : {-1.0, 1.0}) {
      const double phi = Angle(mid + sign * half * kGaussX[k]);
      sum += kGaussW[k] * Eigen::Vector2d(std::cos(phi), std::sin(phi));
    }
  return table_[nodes_ + j] + sum * half;
}

double SurfaceModel::Height(const Eigen::Vector2d& uv, Eigen::Vector2d* gradient) const {
  double h = 0;
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  for (const GaussianBump& b : bumps_) {
    const Eigen::Vector2d r = uv - b.center_mm;
    const double e = b.height_mm * std::exp(-r.squaredNorm() / (2 * b.sigma_mm * b.sigma_mm));
    h += e;
    g -= e * r / (b.sigma_mm * b.sigma_mm);
  }
  if (gradient) *gradient = g;
  return h;
}

Eigen::Vector3d SurfaceModel::Point(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d p = uv - 0.5 * size_;
  if (type_ == Type::kHeightfield) return {p.x(), p.y(), -Height(uv)};
  const Eigen::Vector2d q = plane_.Apply(p);
  const double s = q.dot(d_), t = q.dot(e_);
  const Eigen::Vector2d xz = Curve(s);
  const Eigen::Vector2d planar = xz.x() * d_ + t * e_;
  return {planar.x(), planar.y(), -xz.y()};
}

Eigen::Vector3d SurfaceModel::Normal(const Eigen::Vector2d& uv) const {
  if (type_ == Type::kHeightfield) {
    Eigen::Vector2d g;
    Height(uv, &g);
    return Eigen::Vector3d(-g.x(), -g.y(), -1.0).normalized();
  }
  const double s = plane_.Apply(uv - 0.5 * size_).dot(d_);
  const double phi = Angle(s);
  // Perpendicular to the curve tangent (cos phi d, -sin phi) and to e; -z when flat.
  return {-std::sin(phi) * d_.x(), -std::sin(phi) * d_.y(), -std::cos(phi)};
}

Eigen::Vector2d SurfaceModel::ClosestUv(const Eigen::Vector3d& local) const {
  constexpr int kGrid = 40;
  Eigen::Vector2d best = 0.5 * size_;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= kGrid; ++i)
    for (int j = 0; j <= kGrid; ++j) {
      const Eigen::Vector2d uv(size_.x() * i / kGrid, size_.y() * j / kGrid);
      const double d2 = (Point(uv) - local).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = uv;
      }
    }
  // Gauss-Newton with numeric Jacobian, clamped to the template rectangle.
  const double h = 1e-4 * size_.maxCoeff();
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector3d r = Point(best) - local;
    Eigen::Matrix<double, 3, 2> J;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d dp = Eigen::Vector2d::Zero();
      dp[k] = h;
      J.col(k) = (Point(best + dp) - Point(best - dp)) / (2 * h);
    }
    const Eigen::Vector2d delta = (J.transpose() * J).ldlt().solve(-J.transpose() * r);
    Eigen::Vector2d next = best + delta;
    next = next.cwiseMax(Eigen::Vector2d::Zero()).cwiseMin(size_);
    const bool done = (next - best).norm() < 1e-9 * size_.maxCoeff();
    best = next;
    if (done) break;
  }
  return best;
}

}  // namespace defrecon
