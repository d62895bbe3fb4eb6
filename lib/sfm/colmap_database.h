#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "features/features.h"
#include "sfm/view_matching.h"

namespace defrecon {

// A camera row of a COLMAP database: model by COLMAP name, parameters in COLMAP's pixel
// convention (centre of the top-left pixel at 0.5).
struct ColmapCamera {
  std::string model;  // "SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV"
  int width = 0, height = 0;
  std::vector<double> params;
  bool prior_focal_length = false;  // true: the focal length is known, not a guess
};

// A view: its image name (relative to the image folder COLMAP is given), its camera (index
// into the camera list) and the project's own features, in pixels with the centre of pixel 0
// at 0 (features.h); COLMAP's +0.5 shift is applied on writing and removed on reading.
struct ColmapView {
  std::string name;
  int camera = 0;
  Features features;
};

// COLMAP's numeric model id and parameter count; fails naming `where` for other models.
int ColmapModelId(const std::string& model, size_t* num_params, const std::string& where);

// Creates a COLMAP 3.8 database (its schema, written here) holding the cameras, the views and
// their keypoints (x, y, scale, orientation) and RootSIFT descriptors, and the views' raw
// matches when given (COLMAP's matcher then only verifies them). Camera i gets camera_id
// i + 1 and view i image_id i + 1. The file must not exist.
void WriteColmapDatabase(const std::filesystem::path& path,
                         const std::vector<ColmapCamera>& cameras,
                         const std::vector<ColmapView>& views,
                         const std::vector<ViewPairMatches>& matches = {});

struct ColmapDatabaseContents {
  std::vector<ColmapCamera> cameras;  // in camera_id order
  std::vector<ColmapView> views;      // in image_id order
  int verified_pairs = 0;             // two-view geometries with inliers (after matching)
};

// Reads what WriteColmapDatabase writes (and COLMAP's matcher adds).
ColmapDatabaseContents ReadColmapDatabase(const std::filesystem::path& path);

}  // namespace defrecon
