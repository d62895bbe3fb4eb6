#include <gtest/gtest.h>

#include <limits>

#include "features/descriptor_forest.h"
#include "features/sift_extractor.h"
#include "option_checks.h"

namespace defrecon {
namespace {

using testing::ExpectRefused;

TEST(SiftOptions, CheckRefusesValuesOutOfRange) {
  ExpectRefused<SiftOptions>("max_features", [](SiftOptions& o) { o.max_features = -1; });
  ExpectRefused<SiftOptions>("max_image_size", [](SiftOptions& o) { o.max_image_size = -5; });
  ExpectRefused<SiftOptions>("contrast_threshold",
                             [](SiftOptions& o) { o.contrast_threshold = 0; });
  ExpectRefused<SiftOptions>("edge_threshold", [](SiftOptions& o) {
    o.edge_threshold = std::numeric_limits<double>::quiet_NaN();
  });
  // The extractor checks its options itself, before it looks at the image.
  SiftOptions bad;
  bad.max_features = -1;
  EXPECT_THROW(ExtractFeatures(cv::Mat(8, 8, CV_8U, cv::Scalar(0)), bad), Error);
}

TEST(ForestOptions, CheckRefusesValuesOutOfRange) {
  ExpectRefused<ForestOptions>("trees", [](ForestOptions& o) { o.trees = 0; });
  ExpectRefused<ForestOptions>("leaf_size", [](ForestOptions& o) { o.leaf_size = 0; });
  EXPECT_EQ(ForestOptions().leaf_size, kDefaultLeafSize);
}

}  // namespace
}  // namespace defrecon
