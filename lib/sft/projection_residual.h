#pragma once

#include <Eigen/Core>

namespace defrecon {

// The reprojection residual of camera-frame point `p` (modified: a point behind the camera is
// moved just in front of it, so the residual stays finite and its loss large) through K, fx
// and fy times `scale` (1 for a calibrated camera, free when the focal length is refined for
// a photo without calibration), minus the observed `pixel`. No skew beyond K(0, 1). Templated
// for Ceres' automatic differentiation; the rigid refinement and the rolled start use it, the
// deformable refinement its hand-made derivatives (refinement.cc, tested against it).
template <typename T>
void ProjectionResidual(const Eigen::Matrix3d& K, const Eigen::Vector2d& pixel, const T* scale,
                        T p[3], T r[2]) {
  if (p[2] <= T(1e-9)) p[2] = T(1e-9);
  const T x = p[0] / p[2], y = p[1] / p[2];
  r[0] = scale[0] * (T(K(0, 0)) * x + T(K(0, 1)) * y) + T(K(0, 2)) - T(pixel.x());
  r[1] = scale[0] * T(K(1, 1)) * y + T(K(1, 2)) - T(pixel.y());
}

}  // namespace defrecon
