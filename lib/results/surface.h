#pragma once

#include <Eigen/Core>
#include <vector>

#include "geometry/rigid_pose.h"

namespace defrecon {

// R = Rz * Ry * Rx from angles in degrees.
Eigen::Matrix3d RotationFromEulerDeg(const Eigen::Vector3d& xyz_deg);

// A true surface, parameterized by template coordinates (u, v) over [0, W] x [0, H] mm, in
// the object's local frame: origin at the template centre, x along u, y along v, and the
// front side facing local -z (so the identity pose shows the front to the camera).
//
// Developable sheets: an isometric generalised cylinder. The sheet is bent along the unit
// direction d = (cos a, sin a) of the (u, v) plane with curvature k(s) = sum_i c_i (s / L)^i,
// s the signed arc length along d from the centre and L the largest |s| over the sheet
// corners; lines across d stay straight. Arc length is preserved exactly, so (u, v) maps to
// the 3D point a flexible but unstretchable sheet would put there.
//
// A sheet that is not only bent may first have its flat plane mapped (PlaneMap, about the
// template centre): stretched (an extensible sheet) or conformally (a sheet whose local scale
// varies but angles are kept). The bend then acts on the mapped plane, isometric over it.
//
// Non-developable objects: a heightfield over the W x H footprint, height (towards the
// front) a sum of Gaussian bumps.
struct PlaneMap {
  enum class Type { kNone, kStretch, kConformal };
  Type type = Type::kNone;
  // Stretch: by scale.x() along direction (cos a, sin a) of the (u, v) plane (a = direction_deg,
  // from +u towards +v) and scale.y() across it.
  Eigen::Vector2d scale = Eigen::Vector2d::Ones();
  double direction_deg = 0;  // stretch: of scale.x(); conformal: where the scale grows
  // Conformal: f(z) = z + k z^2 on z = x + i y, (x, y) from the template centre, local scale
  // |f'(z)| = |1 + 2 k z|; k = c / (2 R) e^(-i a), R the half diagonal, keeps it within
  // [1 - c, 1 + c] over the sheet, reaching both ends at the corners when a points at one.
  double scale_change = 0;                               // c
  Eigen::Vector2d k_per_mm = Eigen::Vector2d::Zero();    // k as (re, im)
  Eigen::Matrix2d linear = Eigen::Matrix2d::Identity();  // stretch: the matrix

  static PlaneMap Stretch(const Eigen::Vector2d& scale, double direction_deg);
  static PlaneMap Conformal(const Eigen::Vector2d& size_mm, double scale_change,
                            double direction_deg);
  // The mapped point and the Jacobian of the map at a point relative to the template centre.
  Eigen::Vector2d Apply(const Eigen::Vector2d& p) const;
  Eigen::Matrix2d Jacobian(const Eigen::Vector2d& p) const;
};

struct GaussianBump {
  Eigen::Vector2d center_mm = Eigen::Vector2d::Zero();  // in (u, v)
  double height_mm = 0;
  double sigma_mm = 1;
};

class SurfaceModel {
 public:
  enum class Type { kGeneralisedCylinder, kHeightfield };

  // With a plane map, L is the largest |s| over the mapped sheet's boundary.
  static SurfaceModel Cylinder(const Eigen::Vector2d& size_mm, double direction_deg,
                               std::vector<double> curvature_per_mm, PlaneMap plane_map = {});
  static SurfaceModel Heightfield(const Eigen::Vector2d& size_mm, std::vector<GaussianBump> bumps);
  // A flat sheet.
  static SurfaceModel Flat(const Eigen::Vector2d& size_mm) { return Cylinder(size_mm, 0, {}); }

  Type type() const { return type_; }
  const Eigen::Vector2d& size_mm() const { return size_; }
  double direction_deg() const { return direction_deg_; }
  const std::vector<double>& curvature_per_mm() const { return curvature_; }
  const std::vector<GaussianBump>& bumps() const { return bumps_; }
  const PlaneMap& plane_map() const { return plane_; }

  // Local-frame point and unit front normal of template point (u, v).
  Eigen::Vector3d Point(const Eigen::Vector2d& uv) const;
  Eigen::Vector3d Normal(const Eigen::Vector2d& uv) const;

  // Heightfield only: height towards the front and its gradient.
  double Height(const Eigen::Vector2d& uv, Eigen::Vector2d* gradient = nullptr) const;

  // Closest point of the surface (restricted to the template rectangle) to a local point, as
  // template coordinates; a dense search then Gauss-Newton, so it finds the global minimum
  // for smooth surfaces.
  Eigen::Vector2d ClosestUv(const Eigen::Vector3d& local) const;

  double Diagonal() const { return size_.norm(); }

 private:
  // Cylinder: bending angle at arc length s, and the curve (X(s), Z(s)) with unit speed.
  double Angle(double s) const;
  Eigen::Vector2d Curve(double s) const;
  void BuildCurveTable();

  Type type_ = Type::kGeneralisedCylinder;
  Eigen::Vector2d size_ = Eigen::Vector2d::Ones();
  double direction_deg_ = 0;
  std::vector<double> curvature_;
  std::vector<GaussianBump> bumps_;
  PlaneMap plane_;
  // Cylinder tables: d, e in the (u, v) plane; L; curve at s = j * step, j = -n..n.
  Eigen::Vector2d d_ = Eigen::Vector2d::UnitX(), e_ = Eigen::Vector2d::UnitY();
  double half_length_ = 1;
  double step_ = 1;
  int nodes_ = 0;
  std::vector<Eigen::Vector2d> table_;
};

}  // namespace defrecon
