// Feature extraction cost against plain OpenCV SIFT on the same images, in the same run.
// Issue target: ExtractFeatures (SIFT -> RootSIFT -> uint8) <= 1.2x cv::SIFT::detectAndCompute.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "bench_timing.h"
#include "features/sift_extractor.h"

using namespace defrecon;

int main() {
  cv::setNumThreads(1);  // one core for both, so the ratio is about our code only
  const std::string data = std::string(DEFRECON_SOURCE_DIR) + "/sample_data/";
  const cv::Mat graf = ReadImage(data + "objects/graffiti/graf1.png", false);
  cv::Mat graf2x;
  cv::resize(graf, graf2x, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
  struct Case {
    const char* name;
    cv::Mat image;
  } cases[] = {{"box_in_scene 512x384", ReadImage(data + "real/box_in_scene.png", false)},
               {"graf1 800x640", graf},
               {"graf1 x2 1600x1280", graf2x}};
  SiftOptions options;
  std::printf("%-22s %8s %10s %10s %7s\n", "image", "features", "opencv ms", "ours ms", "ratio");
  double worst = 0;
  for (const Case& c : cases) {
    size_t count = 0;
    const double plain = MedianMs(5, [&] {
      cv::Mat grey;
      cv::cvtColor(c.image, grey, cv::COLOR_BGR2GRAY);
      auto sift = cv::SIFT::create(options.max_features, 3, options.contrast_threshold,
                                   options.edge_threshold);
      std::vector<cv::KeyPoint> kps;
      cv::Mat desc;
      sift->detectAndCompute(grey, cv::noArray(), kps, desc);
      count = kps.size();
    });
    const double ours = MedianMs(5, [&] { count = ExtractFeatures(c.image, options).size(); });
    worst = std::max(worst, ours / plain);
    std::printf("%-22s %8zu %10.1f %10.1f %7.3f\n", c.name, count, plain, ours, ours / plain);
  }
  std::printf("bench_features: worst ratio ours/opencv = %.3f (target <= 1.2)\n", worst);
  return 0;
}
