#include "recognition/hypotheses_file.h"

#include <gtest/gtest.h>

#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

HypothesesFile Example() {
  HypothesesFile f;
  f.image = "/data/photos/a.jpg";
  f.image_width = 640;
  f.image_height = 480;
  f.camera = DefaultCamera(640, 480);
  f.camera.distortion = {0.1, -0.02, 0, 0, 0};
  f.num_features = 1234;
  f.hypotheses = {{1, "graffiti", 3, 0.73, 2, {{5, 7}, {9, 1}}}, {2, "box", 1, 0.12, 0, {}}};
  f.timings_ms = {{"features", 120.5}, {"quantize", 3.25}, {"score", 0.5}};
  return f;
}

TEST(HypothesesFile, RoundTrips) {
  testing::TempDir dir;
  const HypothesesFile f = Example();
  WriteHypothesesFile(dir / "hypotheses.json", f);
  const HypothesesFile g = ReadHypothesesFile(dir / "hypotheses.json");
  EXPECT_EQ(g.image, f.image);
  EXPECT_EQ(g.image_width, 640);
  EXPECT_EQ(g.image_height, 480);
  EXPECT_EQ(g.camera.source, "default");
  EXPECT_TRUE(g.camera.K.isApprox(f.camera.K));
  EXPECT_EQ(g.camera.distortion, f.camera.distortion);
  EXPECT_EQ(g.num_features, 1234);
  ASSERT_EQ(g.hypotheses.size(), 2u);
  EXPECT_EQ(g.hypotheses[0].name, "graffiti");
  EXPECT_EQ(g.hypotheses[0].object_id, 3);
  EXPECT_DOUBLE_EQ(g.hypotheses[0].score, 0.73);
  EXPECT_EQ(g.hypotheses[1].rank, 2);
  EXPECT_EQ(g.hypotheses[0].word_match_pairs, f.hypotheses[0].word_match_pairs);
  EXPECT_TRUE(g.hypotheses[1].word_match_pairs.empty());
  EXPECT_DOUBLE_EQ(g.timings_ms.at("quantize"), 3.25);
  EXPECT_EQ(FeaturesPath(dir / "hypotheses.json", g), dir / "features.feat");
}

TEST(HypothesesFile, BadFieldsNameFileAndField) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "h.json", R"({"format_version": 1, "image": "/a.jpg",
      "image_size": [640], "camera": {}, "features": "features.feat",
      "num_features": 0, "hypotheses": []})");
  try {
    ReadHypothesesFile(dir / "h.json");
    FAIL() << "accepted a bad image_size";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("h.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("image_size"), std::string::npos) << e.what();
  }
  WriteFileAtomic(dir / "v.json", R"({"format_version": 2})");
  EXPECT_THROW(ReadHypothesesFile(dir / "v.json"), Error);
}

// An object name becomes a file name downstream (warps/<name>.json): a path is refused where
// the file is read, naming the field.
TEST(HypothesesFile, ObjectNamesThatArePathsAreRefused) {
  testing::TempDir dir;
  for (const char* name : {"/tmp/x", "../../x", "a/b", "", "X"}) {
    HypothesesFile f = Example();
    f.hypotheses[1].name = name;
    WriteHypothesesFile(dir / "h.json", f);
    testing::ExpectError([&] { ReadHypothesesFile(dir / "h.json"); }, "hypotheses[1].name");
  }
  HypothesesFile twice = Example();
  twice.hypotheses[1].name = twice.hypotheses[0].name;
  WriteHypothesesFile(dir / "t.json", twice);
  testing::ExpectError([&] { ReadHypothesesFile(dir / "t.json"); },
                       "hypotheses[1].name: \"graffiti\" is hypothesised twice");
  HypothesesFile f = Example();
  f.hypotheses[0].word_match_pairs = {{-1, 3}};
  WriteHypothesesFile(dir / "p.json", f);
  EXPECT_THROW(ReadHypothesesFile(dir / "p.json"), Error);
}

}  // namespace
}  // namespace defrecon
