#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "geometry/camera.h"
#include "geometry/mesh.h"

namespace defrecon {

struct OverlayMesh {
  std::string name;
  TriMesh mesh;  // camera frame
};

// The meshes' edges projected into the photo (with its distortion), one colour per object,
// and each object's name at its projected centre.
cv::Mat DrawOverlay(const cv::Mat& photo, const Camera& camera,
                    const std::vector<OverlayMesh>& meshes);

}  // namespace defrecon
