#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace defrecon {

inline constexpr int kDescriptorDim = 128;

// RootSIFT descriptors as 128 uint8 per row, the layout COLMAP stores.
using Descriptors = Eigen::Matrix<uint8_t, Eigen::Dynamic, kDescriptorDim, Eigen::RowMajor>;

struct Keypoint {
  float x = 0, y = 0;     // pixels of the image they came from (centre of pixel 0 at 0)
  float scale = 0;        // SIFT size / 2, in pixels
  float orientation = 0;  // radians
};

// The features of one image.
struct Features {
  int image_width = 0;
  int image_height = 0;
  std::vector<Keypoint> keypoints;
  Descriptors descriptors;

  size_t size() const { return keypoints.size(); }
};

// Keeps the rows in `keep` (in that order).
Features SelectFeatures(const Features& features, const std::vector<int>& keep);

}  // namespace defrecon
