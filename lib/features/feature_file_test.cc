#include "features/feature_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

Features Example() {
  Features f;
  f.image_width = 640;
  f.image_height = 480;
  f.keypoints = {{10.5f, 20.25f, 3.0f, 0.5f}, {100.0f, 200.0f, 1.5f, -1.0f}};
  f.descriptors = Descriptors::Constant(2, kDescriptorDim, 7);
  return f;
}

TEST(FeatureFile, RoundTrips) {
  testing::TempDir dir;
  WriteFeatureFile(dir / "a.feat", Example());
  const Features g = ReadFeatureFile(dir / "a.feat");
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g.image_width, 640);
  EXPECT_FLOAT_EQ(g.keypoints[1].y, 200.0f);
  EXPECT_EQ(g.descriptors, Example().descriptors);
}

// fuzz_features: a file of no features (an image without texture) was read with memcpy to a
// null pointer (undefined behaviour, UBSan's nonnull-attribute).
TEST(FeatureFile, NoFeaturesRoundTrip) {
  testing::TempDir dir;
  Features none;
  none.image_width = 64;
  none.image_height = 48;
  WriteFeatureFile(dir / "none.feat", none);
  const Features g = ReadFeatureFile(dir / "none.feat");
  EXPECT_EQ(g.size(), 0u);
  EXPECT_EQ(g.descriptors.rows(), 0);
  EXPECT_EQ(g.image_height, 48);
}

// NaN, infinite or absurd keypoints used to reach std::vector with a size from them
// ("cannot create std::vector larger than max_size()"): refused naming the file and keypoint.
TEST(FeatureFile, NonFiniteOrAbsurdKeypointsAreRefused) {
  testing::TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const Keypoint bad :
       {Keypoint{nan, 1, 1, 0}, Keypoint{1, inf, 1, 0}, Keypoint{1, 1, -inf, 0},
        Keypoint{1, 1, 1, nan}, Keypoint{3e9f, 1, 1, 0}}) {
    Features f = Example();
    f.keypoints[1] = bad;
    WriteFeatureFile(dir / "bad.feat", f);
    testing::ExpectError([&] { ReadFeatureFile(dir / "bad.feat"); }, "bad.feat: keypoints[1]");
  }
}

// 2^31 pixels turned into a negative int image size.
TEST(FeatureFile, AbsurdImageSizesAreRefused) {
  testing::TempDir dir;
  Features f = Example();
  f.image_width = std::numeric_limits<int>::max();
  WriteFeatureFile(dir / "big.feat", f);
  testing::ExpectError([&] { ReadFeatureFile(dir / "big.feat"); },
                       "big.feat: image_width/height: expected at most 1048576");
}

}  // namespace
}  // namespace defrecon
