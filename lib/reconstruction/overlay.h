#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "geometry/camera.h"
#include "geometry/mesh.h"

namespace defrecon {

struct OverlayMesh {
  std::string name;        // written at the projected centre (with the confidence, when known)
  TriMesh mesh;            // camera frame
  double confidence = -1;  // -1: not known
};

// The meshes' edges projected into the photo (with its distortion), one colour per object,
// or, for a mesh with vertex quality, each edge from red (quality 0) through yellow to green
// (1); each object's name at its projected centre.
cv::Mat DrawOverlay(const cv::Mat& photo, const Camera& camera,
                    const std::vector<OverlayMesh>& meshes);

}  // namespace defrecon
