#include "features/sift_extractor.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {

Descriptors RootSiftToBytes(const cv::Mat& sift) {
  Descriptors out(sift.rows, kDescriptorDim);
  for (int r = 0; r < sift.rows; ++r) {
    const float* d = sift.ptr<float>(r);
    double l1 = 0;
    for (int k = 0; k < kDescriptorDim; ++k) l1 += std::abs(d[k]);
    const double inv = l1 > 0 ? 1.0 / l1 : 0.0;
    for (int k = 0; k < kDescriptorDim; ++k) {
      const double v = 512.0 * std::sqrt(std::abs(d[k]) * inv);
      out(r, k) = static_cast<uint8_t>(std::min(255.0, std::round(v)));
    }
  }
  return out;
}

void SiftOptions::Check() const {
  CheckAtLeast("SiftOptions", "max_features", max_features, 0);
  CheckAtLeast("SiftOptions", "max_image_size", max_image_size, 0);
  CheckPositive("SiftOptions", "contrast_threshold", contrast_threshold);
  CheckPositive("SiftOptions", "edge_threshold", edge_threshold);
}

Features ExtractFeatures(const cv::Mat& image, const SiftOptions& options) {
  options.Check();
  if (image.empty()) Fail("", "image", "empty image");
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (image.channels() == 4) cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
  double scale = 1.0;
  const int longer = std::max(grey.cols, grey.rows);
  if (options.max_image_size > 0 && longer > options.max_image_size) {
    scale = static_cast<double>(options.max_image_size) / longer;
    cv::resize(grey, grey, cv::Size(), scale, scale, cv::INTER_AREA);
  }
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(std::max(0, options.max_features), 3,
                                            options.contrast_threshold, options.edge_threshold);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  sift->detectAndCompute(grey, cv::noArray(), kps, desc);
  // The scale space (~250 MB per megapixel) is freed in pieces the allocator keeps for the
  // next image. Past a few megapixels it is the peak of a query: give it back, so that what
  // follows (the mapped index) does not add to it. Not below: faulting the memory in again
  // for every photo of a batch turns into system time.
  const bool large = static_cast<double>(grey.cols) * grey.rows > 2.0e6;
  sift.release();
  grey.release();
  if (large) malloc_trim(0);
  Features f;
  f.image_width = image.cols;
  f.image_height = image.rows;
  f.keypoints.resize(kps.size());
  // OpenCV keypoints are in pixel-centre coordinates; undo the downscale about centres.
  const double inv = 1.0 / scale;
  for (size_t i = 0; i < kps.size(); ++i) {
    Keypoint& k = f.keypoints[i];
    k.x = static_cast<float>((kps[i].pt.x + 0.5) * inv - 0.5);
    k.y = static_cast<float>((kps[i].pt.y + 0.5) * inv - 0.5);
    k.scale = static_cast<float>(0.5 * kps[i].size * inv);
    k.orientation = static_cast<float>(kps[i].angle * M_PI / 180.0);
  }
  f.descriptors = desc.empty() ? Descriptors(0, kDescriptorDim) : RootSiftToBytes(desc);
  return f;
}

Features ExtractFeaturesFromFile(const std::filesystem::path& path, const SiftOptions& options) {
  return ExtractFeatures(ReadImage(path, true), options);
}

}  // namespace defrecon
