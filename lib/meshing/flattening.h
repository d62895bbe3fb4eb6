#pragma once

#include <Eigen/Core>
#include <vector>

#include "geometry/mesh.h"

namespace defrecon {

// The template metric per face is geometry/mesh.h FaceMetrics.

// How far P is from T: per face corner angles and per face areas compared.
struct FlatteningDistortion {
  double mean_angle_deg = 0;  // mean over corners of |angle in P - angle in T|
  double max_angle_deg = 0;
  double mean_area = 0;   // area-weighted mean over faces of |log(area P / area T)|
  double area_ratio = 0;  // total area P / total area T
};
FlatteningDistortion MeasureFlattening(const TriMesh& mesh);

}  // namespace defrecon
