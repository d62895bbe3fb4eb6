// detect-warp end to end: a database of the sample objects, the photo folders recognize would
// leave (features.feat + hypotheses.json), the warps written.
#include <gtest/gtest.h>

#include "features/feature_file.h"
#include "features/sift_extractor.h"
#include "objectdb/object_database.h"
#include "objects/manifest.h"
#include "objects/sheet_template.h"
#include "testing.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

// The database of two sample objects and the features of the real photo graf3.
void PrepareDatabase(const fs::path& dir) {
  ObjectDatabase db(dir / "objects.db", ObjectDatabase::Mode::kCreate);
  for (const char* name : {"graffiti", "box"}) {
    const ObjectManifest m = ReadManifest(testing::SampleData(std::string("objects/") + name));
    const SheetTemplate s = BuildSheetTemplate(ReadImage(m.ImagePath(0), false), m, {}, name);
    db.PutObject(MakeSheetEntry(MakeObjectRecord(m), m.size_mm, s.features, s.px_per_mm, 0, 400,
                                std::nullopt));
  }
  WriteFeatureFile(dir / "graf3.feat",
                   ExtractFeaturesFromFile(testing::SampleData("real/graf3.png"), {}));
}

TEST(DetectWarpToolSharedSetup, Prepare) {
  const fs::path dir = testing::SharedSetup::Prepare("detect_warp", PrepareDatabase);
  EXPECT_GT(ReadFeatureFile(dir / "graf3.feat").size(), 1000u);
}

// The cases read the shared folder and write photo folders into their own.
class DetectWarpTool : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared_ = testing::SharedSetup::Get("detect_warp", PrepareDatabase);
    graf3_ = new Features(ReadFeatureFile(shared_ / "graf3.feat"));
  }
  static void TearDownTestSuite() { delete graf3_; }
  static fs::path Db() { return shared_ / "objects.db"; }

  // OUT/<stem>/ as recognize writes it, hypothesising `names` in that order.
  fs::path MakeStem(const std::string& stem, const std::vector<std::string>& names,
                    const std::vector<double>& distortion = {}) {
    const fs::path d = tmp_.path() / "out" / stem;
    fs::create_directories(d);
    WriteFeatureFile(d / "features.feat", *graf3_);
    Json hyps = Json::array();
    for (size_t i = 0; i < names.size(); ++i)
      hyps.push_back({{"rank", i + 1}, {"name", names[i]}, {"object_id", 7}, {"score", 0.5}});
    const double f = 1.2 * 800;
    const Json j = {{"format_version", 1},
                    {"image", testing::SampleData("real/graf3.png").string()},
                    {"image_size", {800, 640}},
                    {"camera",
                     {{"source", "default"},
                      {"width", 800},
                      {"height", 640},
                      {"K", {{f, 0, 399.5}, {0, f, 319.5}, {0, 0, 1}}},
                      {"distortion", distortion}}},
                    {"features", "features.feat"},
                    {"num_features", graf3_->size()},
                    {"hypotheses", hyps},
                    {"timings_ms", Json::object()}};
    WriteJsonFile(d / "hypotheses.json", j);
    return d;
  }

  static fs::path shared_;
  static Features* graf3_;
  testing::TempDir tmp_;
};
fs::path DetectWarpTool::shared_;
Features* DetectWarpTool::graf3_ = nullptr;

TEST_F(DetectWarpTool, AcceptsThePosterAndRejectsTheRestWithReasons) {
  const fs::path stem = MakeStem("graf3", {"graffiti", "gone", "box"});
  const auto r = testing::RunTool("detect-warp", "-q --db " + Db().string() + " " + stem.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json graffiti = ReadJsonFile(stem / "warps" / "graffiti.json");
  EXPECT_EQ(graffiti["status"], "accepted");
  EXPECT_GE(graffiti["num_inliers"].get<int>(), 300);
  EXPECT_EQ(graffiti["warp"]["maps"], "template_mm_to_undistorted_px");
  EXPECT_EQ(graffiti["warp"]["smoothing"]["method"], "leave-one-out-cv");
  EXPECT_GT(graffiti["warp"]["min_jacobian_det"].get<double>(), 0);
  // The object absent from the database is a rejection with its reason, not an error.
  const Json gone = ReadJsonFile(stem / "warps" / "gone.json");
  EXPECT_EQ(gone["status"], "rejected");
  EXPECT_NE(gone["reason"].get<std::string>().find("not in the database"), std::string::npos);
  const Json box = ReadJsonFile(stem / "warps" / "box.json");
  EXPECT_EQ(box["status"], "rejected");
  EXPECT_FALSE(box["reason"].get<std::string>().empty());
  // Without distortion the undistorted pixels are the detected ones.
  const Json& m = graffiti["inliers"][0];
  EXPECT_EQ(m["px"], m["px_undistorted"]);

  // A second run finds the warps up to date; --force redoes them identically.
  const std::string before = testing::FileBytes(stem / "warps" / "graffiti.json");
  const auto again = testing::RunTool("detect-warp", "--db " + Db().string() + " " + stem.string());
  EXPECT_EQ(again.exit_code, 0);
  EXPECT_NE(again.err.find("up to date"), std::string::npos) << again.err;
  const auto forced = testing::RunTool(
      "detect-warp", "-q -j 1 --force --db " + Db().string() + " " + stem.string());
  EXPECT_EQ(forced.exit_code, 0) << forced.err;
  // Timings differ between runs; everything else must not, whatever the thread count.
  Json a = Json::parse(before), b = ReadJsonFile(stem / "warps" / "graffiti.json");
  a.erase("timings_ms");
  b.erase("timings_ms");
  EXPECT_EQ(a, b);
}

TEST_F(DetectWarpTool, DistortedCameraMatchesInUndistortedPixels) {
  const fs::path stem = MakeStem("graf3_distorted", {"graffiti"}, {-0.05, 0.01, 0, 0});
  const auto r = testing::RunTool("detect-warp", "-q --db " + Db().string() + " " + stem.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json w = ReadJsonFile(stem / "warps" / "graffiti.json");
  ASSERT_EQ(w["status"], "accepted") << w.value("reason", "");
  // A corner feature moves by more than a pixel under this barrel distortion.
  double max_shift = 0;
  for (const Json& m : w["inliers"]) {
    const double dx = m["px"][0].get<double>() - m["px_undistorted"][0].get<double>();
    const double dy = m["px"][1].get<double>() - m["px_undistorted"][1].get<double>();
    max_shift = std::max(max_shift, std::hypot(dx, dy));
  }
  EXPECT_GT(max_shift, 1.0);
}

TEST_F(DetectWarpTool, MissingInputsAreErrorsNamingTheFile) {
  const fs::path no_hyp = tmp_.path() / "out" / "nohyp";
  fs::create_directories(no_hyp);
  auto r = testing::RunTool("detect-warp", "--db " + Db().string() + " " + no_hyp.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("hypotheses.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(no_hyp / "warps"));

  const fs::path no_feat = MakeStem("nofeat", {"graffiti"});
  fs::remove(no_feat / "features.feat");
  r = testing::RunTool("detect-warp", "--db " + Db().string() + " " + no_feat.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("features.feat"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(no_feat / "warps"));

  // A good photo in the same batch is still processed.
  const fs::path good = MakeStem("good", {"graffiti"});
  r = testing::RunTool("detect-warp",
                       "-q --db " + Db().string() + " " + no_hyp.string() + " " + good.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(fs::exists(good / "warps" / "graffiti.json"));

  EXPECT_EQ(testing::RunTool("detect-warp", good.string()).exit_code, 2);  // no --db
  EXPECT_EQ(testing::RunTool("detect-warp",
                             "--db " + Db().string() + " --rejection ransac " + good.string())
                .exit_code,
            1);
}

// A hypothesis listed twice is refused where hypotheses.json is read (it used to pass here and
// fail in reconstruct, naming reconstruct's own output).
TEST_F(DetectWarpTool, DuplicatedHypothesesAreRefused) {
  const fs::path stem = MakeStem("twice", {"graffiti", "box", "graffiti"});
  const auto r = testing::RunTool("detect-warp", "--db " + Db().string() + " " + stem.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("hypotheses.json: hypotheses[2].name"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(stem / "warps"));
}

// An object name read from hypotheses.json becomes a file name (warps/<name>.json): a name
// that is a path is refused where the file is read, and nothing is written anywhere.
TEST_F(DetectWarpTool, ObjectNamesThatArePathsWriteNothing) {
  const fs::path outside = tmp_.path() / "outside";
  for (const std::string& name :
       {(outside / "x").string(), std::string("../../x"), std::string("../x")}) {
    const fs::path stem = MakeStem("paths", {"graffiti", name});
    const auto r = testing::RunTool("detect-warp", "--db " + Db().string() + " " + stem.string());
    EXPECT_EQ(r.exit_code, 1) << name;
    EXPECT_NE(r.err.find("hypotheses.json: hypotheses[1].name"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(stem / "warps")) << name;
    EXPECT_FALSE(fs::exists(outside)) << name;
    EXPECT_FALSE(fs::exists(tmp_.path() / "x.json"));
    EXPECT_FALSE(fs::exists(tmp_.path() / "out" / "x.json"));
  }
}

}  // namespace
}  // namespace defrecon
