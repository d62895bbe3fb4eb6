// synth-scene and evaluate end to end: the tools on a small spec and on the committed
// evaluation set, and bad input refused with a message naming file and field.
#include <gtest/gtest.h>

#include "testing.h"
#include "util/files.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

using testing::CommandResult;
using testing::RunTool;
using testing::SampleData;

std::string Texture(const std::string& name) {
  return "\"" + SampleData("textures/" + name).string() + "\"";
}

// Two database sheets (one occluding the other), a distractor, an empty photo.
std::string SmallSpec() {
  return R"({"seed": 9, "objects": [
    {"name": "poster", "kind": "developable", "texture": )" +
         Texture("starry_night.jpg") +
         R"(, "size_mm": [300, 240], "sheet_photo": {"width": 300}},
    {"name": "card", "kind": "developable", "texture": )" +
         Texture("fruits.jpg") +
         R"(, "size_mm": [120, 110]},
    {"name": "flyer", "kind": "developable", "in_database": false, "texture": )" +
         Texture("messi5.jpg") +
         R"(, "size_mm": [150, 95]}],
   "photos": [
    {"stem": "two", "width": 320, "height": 240, "fx": 380, "background": )" +
         Texture("home.jpg") + R"(,
     "instances": [{"object": "poster", "center_px": [150, 120], "depth_mm": 900, "rotation_deg": [5, 20, 0],
                    "bend": {"direction_deg": 15, "curvature_per_mm": [0.004, 0.002]}},
                   {"object": "card", "center_px": [200, 140], "depth_mm": 700},
                   {"object": "flyer", "center_px": [60, 60], "depth_mm": 800}]},
    {"stem": "none", "width": 320, "height": 240, "fx": 380}]})";
}

class SynthEval : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_ = tmp_ / "scene.json";
    WriteFileAtomic(spec_, SmallSpec());
  }
  std::string Dir(const std::string& name) const { return (tmp_ / name).string(); }
  testing::TempDir tmp_;
  fs::path spec_;
};

TEST_F(SynthEval, TruthWrittenAsResultEvaluatesToZero) {
  CommandResult r = RunTool("synth-scene", spec_.string() + " --objects " + Dir("objects") +
                                               " --images " + Dir("images") + " --gt " + Dir("gt") +
                                               " --truth-results " + Dir("out") + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp_ / "objects" / "poster" / "object.json"));
  EXPECT_FALSE(fs::exists(tmp_ / "objects" / "flyer"));  // a distractor has no folder
  EXPECT_TRUE(fs::exists(tmp_ / "images" / "two.jpg"));
  EXPECT_TRUE(fs::exists(tmp_ / "images" / "camera.yml"));
  EXPECT_TRUE(fs::exists(tmp_ / "gt" / "two" / "mask.png"));
  EXPECT_TRUE(fs::exists(tmp_ / "gt" / "two" / "poster.visible.png"));

  r = RunTool("evaluate", Dir("out") + " " + Dir("gt") + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_EQ(j["detection"]["true_positives"], 2);
  EXPECT_EQ(j["detection"]["false_positives"], 0);
  EXPECT_EQ(j["detection"]["precision"], 1.0);
  EXPECT_EQ(j["detection"]["recall"], 1.0);
  ASSERT_EQ(j["objects"].size(), 2u);
  for (const Json& o : j["objects"]) {
    EXPECT_LT(o["rmse_mm"].get<double>(), 1e-3);
    EXPECT_GT(o["visible_vertices"].get<int>(), 10);
  }
  r = RunTool("evaluate", Dir("out") + " " + Dir("gt"));
  EXPECT_NE(r.out.find("precision 1.000, recall 1.000"), std::string::npos) << r.out;

  // Drop the poster's result: recall falls to 1/2.
  Json result = ReadJsonFile(tmp_ / "out" / "two" / "result.json");
  Json kept = Json::array();
  for (const Json& o : result["objects"])
    if (o["name"] != "poster") kept.push_back(o);
  result["objects"] = kept;
  WriteJsonFile(tmp_ / "out" / "two" / "result.json", result);
  r = RunTool("evaluate", Dir("out") + " " + Dir("gt") + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out)["detection"]["recall"], 0.5);
}

TEST_F(SynthEval, BadInputIsRefusedAndNothingIsWritten) {
  CommandResult r = RunTool("synth-scene", spec_.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;  // nothing to do
  r = RunTool("synth-scene", spec_.string() + " --images " + Dir("images"));
  EXPECT_EQ(r.exit_code, 2) << r.err;  // --images without --gt

  Json bad = Json::parse(SmallSpec());
  bad["photos"][0]["instances"][0]["depth_mm"] = -3;
  WriteFileAtomic(tmp_ / "bad.json", bad.dump());
  r = RunTool("synth-scene", Dir("bad.json") + " --images " + Dir("images") + " --gt " + Dir("gt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("photos[0].instances[0].depth_mm"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp_ / "gt"));

  bad = Json::parse(SmallSpec());
  bad["objects"][0]["texture"] = "missing.jpg";
  WriteFileAtomic(tmp_ / "bad.json", bad.dump());
  r = RunTool("synth-scene", Dir("bad.json") + " --objects " + Dir("objects"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("missing.jpg"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp_ / "objects" / "poster"));

  // evaluate: a ground-truth photo without a result.
  ASSERT_EQ(RunTool("synth-scene", spec_.string() + " --images " + Dir("images") + " --gt " +
                                       Dir("gt") + " -q --only none")
                .exit_code,
            0);
  fs::create_directories(tmp_ / "out");
  r = RunTool("evaluate", Dir("out") + " " + Dir("gt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("none/result.json"), std::string::npos) << r.err;
}

// The committed evaluation set is what its spec renders, whatever the thread count.
TEST(EvalSet, RegeneratesByteForByte) {
  testing::TempDir tmp;
  const fs::path spec = SampleData("eval/scene.json");
  const CommandResult r = RunTool(
      "synth-scene", spec.string() + " --images " + (tmp / "images").string() + " --gt " +
                         (tmp / "gt").string() + " --only p05-poster-leaflet-distractor -q -j 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"images/p05-poster-leaflet-distractor.jpg", "images/camera.yml",
                        "gt/p05-poster-leaflet-distractor/ground_truth.json",
                        "gt/p05-poster-leaflet-distractor/mask.png",
                        "gt/p05-poster-leaflet-distractor/leaflet.visible.png"})
    EXPECT_EQ(testing::FileBytes(tmp / f), testing::FileBytes(SampleData(std::string("eval/") + f)))
        << f;
}

}  // namespace
}  // namespace defrecon
