#pragma once

#include <filesystem>
#include <opencv2/core.hpp>

#include "features/features.h"
#include "imageio/image_io.h"

namespace defrecon {

struct SiftOptions {
  // Strongest features kept per image (0: all).
  int max_features = 8000;
  // Images whose longer side exceeds this are downscaled before detection; keypoints are
  // reported in the original image's pixels.
  int max_image_size = 3200;
  // Below OpenCV's 0.04: at 0.03 and 0.04 make eval lost the hard photo's magazine (p09) and
  // was less accurate on p02's; it costs more time than plain SIFT (README, measured section).
  double contrast_threshold = 0.02;
  double edge_threshold = 10.0;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// One extractor for the database and the queries: OpenCV SIFT -> RootSIFT -> uint8.
Features ExtractFeatures(const cv::Mat& image, const SiftOptions& options);

// Loads the image (fails naming it when unreadable or empty) and extracts.
Features ExtractFeaturesFromFile(const std::filesystem::path& path, const SiftOptions& options);

// RootSIFT (Arandjelovic & Zisserman 2012): L1-normalise, square root, then 512 v rounded
// and clipped to uint8, COLMAP's quantisation. `sift` is N x 128 CV_32F.
Descriptors RootSiftToBytes(const cv::Mat& sift);

}  // namespace defrecon
