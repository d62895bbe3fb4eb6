// recognize and index-vocab on real photos: the sample objects ingested by the pipeline.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "objectdb/object_database.h"
#include "objectdb/sqlite.h"
#include "testing.h"
#include "util/files.h"
#include "util/json_io.h"

namespace defrecon {
namespace {

using testing::CommandResult;

// One database of the three developable sample objects (the others need COLMAP, slow for a
// shared setup), built through pipelines/ingest.mk.
void PrepareDatabase(const fs::path& dir) {
  fs::create_directories(dir / "objects");
  for (const char* name : {"box", "graffiti", "sudoku"})
    fs::copy(testing::SampleData("objects") / name, dir / "objects" / name,
             fs::copy_options::recursive);
  testing::SaveResult(dir, "ingest",
                      testing::RunShell(testing::PipelineCommand("ingest.mk") +
                                        " OBJECTS=" + (dir / "objects").string() +
                                        " DB=" + (dir / "objects.db").string() +
                                        " WORK=" + (dir / "work").string() + " -j2"));
}

TEST(RecognitionSharedSetup, Prepare) {
  const CommandResult r =
      testing::LoadResult(testing::SharedSetup::Prepare("recognition", PrepareDatabase), "ingest");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

// The cases read the shared database; those that change a database change a copy.
class Recognition : public ::testing::Test {
 protected:
  // A throw here would only skip the tests (and CTest would count them as passed), so it is
  // caught and every test asserts the setup went through.
  static void SetUpTestSuite() {
    try {
      shared_ = testing::SharedSetup::Get("recognition", PrepareDatabase);
      ingest_ = testing::LoadResult(shared_, "ingest");
    } catch (const std::exception& e) {
      ingest_.err = e.what();
    }
  }
  void SetUp() override {
    ASSERT_EQ(ingest_.exit_code, 0) << ingest_.out << ingest_.err;
    ASSERT_NE(ingest_.out.find("index-vocab"), std::string::npos) << ingest_.out;
  }
  static fs::path Db() { return shared_ / "objects.db"; }
  static fs::path DefaultIndexFile() { return shared_ / "objects.db.rindex"; }

  CommandResult Recognize(const std::string& args, const fs::path& db = Db()) {
    return testing::RunTool("recognize",
                            "--db " + db.string() + " -o " + out_.path().string() + " " + args);
  }
  Json Hypotheses(const std::string& stem) {
    return ReadJsonFile(out_.path() / stem / "hypotheses.json");
  }
  static std::vector<std::string> Names(const Json& h) {
    std::vector<std::string> names;
    for (const Json& x : h["hypotheses"]) names.push_back(x["name"]);
    return names;
  }

  static fs::path shared_;
  static CommandResult ingest_;
  testing::TempDir out_;
};
fs::path Recognition::shared_;
CommandResult Recognition::ingest_;

TEST_F(Recognition, FindsTheObjectsOfRealPhotos) {
  const CommandResult r = Recognize(testing::SampleData("real").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // graf3: the graffiti wall seen at an angle (a ground-truth homography from graf1).
  const Json graf3 = Hypotheses("graf3");
  ASSERT_FALSE(Names(graf3).empty());
  EXPECT_EQ(Names(graf3)[0], "graffiti");
  // box_in_scene: the box among clutter; in the top 5.
  const std::vector<std::string> box = Names(Hypotheses("box_in_scene"));
  EXPECT_NE(std::find(box.begin(), box.end(), "box"), box.end());
  EXPECT_LE(box.size(), 5u);
  // The contract with detect-warp.
  EXPECT_EQ(graf3["format_version"], 1);
  EXPECT_EQ(fs::path(graf3["image"].get<std::string>()),
            fs::absolute(testing::SampleData("real/graf3.png")).lexically_normal());
  EXPECT_EQ(graf3["image_size"], Json::array({800, 640}));
  EXPECT_EQ(graf3["camera"]["source"], "default");
  EXPECT_DOUBLE_EQ(graf3["camera"]["K"][0][0].get<double>(), 1.2 * 800);
  EXPECT_NE(r.err.find("default camera"), std::string::npos) << r.err;
  EXPECT_EQ(graf3["features"], "features.feat");
  EXPECT_GT(graf3["num_features"].get<int>(), 1000);
  // features.feat: header (28 bytes) + 16 + 128 bytes per feature.
  EXPECT_EQ(fs::file_size(out_.path() / "graf3" / "features.feat"),
            28u + 144u * graf3["num_features"].get<size_t>());
  // Ranked by word matches (then score); the true object has by far the most.
  int previous = 1 << 30;
  for (const Json& h : graf3["hypotheses"]) {
    EXPECT_LE(h["word_matches"].get<int>(), previous);
    EXPECT_GT(h["score"].get<double>(), 0);
    previous = h["word_matches"].get<int>();
  }
  ASSERT_GE(graf3["hypotheses"].size(), 1u);
  const int best = graf3["hypotheses"][0]["word_matches"].get<int>();
  EXPECT_GT(best, 100);
  if (graf3["hypotheses"].size() > 1) {
    EXPECT_GT(best, 5 * graf3["hypotheses"][1]["word_matches"].get<int>());
  }
  for (const char* stage : {"features", "quantize", "score", "word_matches"})
    EXPECT_TRUE(graf3["timings_ms"].contains(stage)) << stage;
}

TEST_F(Recognition, EachObjectsOwnSheetRanksItFirst) {
  for (const char* name : {"box", "graffiti", "sudoku"})
    fs::copy_file(shared_ / "work" / name / "rectified.jpg", out_ / (std::string(name) + ".jpg"));
  fs::create_directories(out_ / "q");
  for (const char* name : {"box", "graffiti", "sudoku"})
    fs::rename(out_ / (std::string(name) + ".jpg"), out_ / "q" / (std::string(name) + ".jpg"));
  const CommandResult r = Recognize((out_ / "q").string() + " --max-hypotheses 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"box", "graffiti", "sudoku"}) {
    const Json h = Hypotheses(name);
    ASSERT_FALSE(Names(h).empty()) << name;
    EXPECT_EQ(Names(h)[0], name);
    EXPECT_LE(Names(h).size(), 2u);
  }
}

TEST_F(Recognition, CameraFileBesideThePhotoIsRecorded) {
  fs::create_directories(out_ / "images");
  fs::copy_file(testing::SampleData("real/graf3.png"), out_ / "images" / "g.png");
  WriteFileAtomic(
      out_ / "images" / "g.camera.yml",
      "%YAML:1.0\nimage_width: 800\nimage_height: 640\ncamera_matrix: !!opencv-matrix\n"
      "  rows: 3\n  cols: 3\n  dt: d\n  data: [ 700., 0., 401., 0., 710., 322., 0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n  rows: 5\n  cols: 1\n  dt: d\n"
      "  data: [ 0.01, 0., 0., 0., 0. ]\n");
  const CommandResult r = Recognize((out_ / "images").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json h = Hypotheses("g");
  EXPECT_NE(h["camera"]["source"].get<std::string>().find("g.camera.yml"), std::string::npos);
  EXPECT_DOUBLE_EQ(h["camera"]["K"][1][1].get<double>(), 710);
  EXPECT_DOUBLE_EQ(h["camera"]["distortion"][0].get<double>(), 0.01);
  EXPECT_EQ(r.err.find("default camera"), std::string::npos) << r.err;
}

// Non-finite or absurd numbers in a camera file are refused where the file is read, naming
// the file and the field; the photo fails alone and nothing is written for it.
TEST_F(Recognition, CameraFilesWithNonFiniteOrAbsurdNumbersAreRefused) {
  const auto camera = [](const std::string& k, const std::string& d, const std::string& w) {
    return "%YAML:1.0\nimage_width: " + w +
           "\nimage_height: 640\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
           "  data: [ " +
           k +
           " ]\ndistortion_coefficients: !!opencv-matrix\n  rows: 5\n"
           "  cols: 1\n  dt: d\n  data: [ " +
           d + " ]\n";
  };
  const std::string good_k = "700., 0., 401., 0., 710., 322., 0., 0., 1.";
  const std::string good_d = "0.01, 0., 0., 0., 0.";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {camera(".nan, 0., 401., 0., 710., 322., 0., 0., 1.", good_d, "800"), "camera_matrix"},
      {camera(".inf, 0., 401., 0., 710., 322., 0., 0., 1.", good_d, "800"), "camera_matrix"},
      {camera("700., 0., 401., 0., 710., 322., 0.5, 0., 1.", good_d, "800"), "camera_matrix"},
      {camera("-700., 0., 401., 0., 710., 322., 0., 0., 1.", good_d, "800"), "camera_matrix"},
      {camera(good_k, "0.01, .nan, 0., 0., 0.", "800"), "distortion_coefficients[1]"},
      {camera(good_k, "1e300, 0., 0., 0., 0.", "800"), "distortion_coefficients[0]"},
      {camera(good_k, good_d, "1e9"), "image_width/image_height"}};
  for (size_t i = 0; i < cases.size(); ++i) {
    const fs::path dir = out_.path() / ("cam" + std::to_string(i));
    fs::create_directories(dir);
    fs::copy_file(testing::SampleData("real/graf3.png"), dir / "g.png");
    WriteFileAtomic(dir / "g.camera.yml", cases[i].first);
    const fs::path out = out_.path() / ("cam_out" + std::to_string(i));
    const CommandResult r =
        testing::RunTool("recognize", "--db " + Db().string() + " -o " + out.string() + " " +
                                          (dir / "g.png").string());
    EXPECT_NE(r.exit_code, 0) << i;
    EXPECT_NE(r.err.find("g.camera.yml: " + cases[i].second), std::string::npos)
        << i << ": " << r.err;
    EXPECT_FALSE(fs::exists(out / "g" / "hypotheses.json")) << i;
  }
}

// A database on a read-only mount (how a cluster shares one) is read: in WAL mode SQLite
// would need to create its -shm file beside it. Writing tools fail clearly there.
TEST_F(Recognition, ReadsADatabaseOnAReadOnlyMount) {
  const fs::path src = out_.path() / "src", mnt = out_.path() / "mnt";
  fs::create_directories(src);
  fs::create_directories(mnt);
  fs::copy_file(Db(), src / "objects.db");
  fs::copy_file(DefaultIndexFile(), src / "objects.db.rindex");
  const auto mount = testing::RunShell("mount --bind " + src.string() + " " + mnt.string() +
                                       " && mount -o remount,bind,ro " + mnt.string());
  if (mount.exit_code != 0) {
    testing::RunShell("umount " + mnt.string() + " 2>/dev/null");
    GTEST_SKIP() << "cannot make a read-only bind mount here: " << mount.err;
  }
  const CommandResult r =
      testing::RunTool("recognize", "--db " + (mnt / "objects.db").string() + " -o " +
                                        (out_.path() / "ro").string() + " " +
                                        testing::SampleData("real/graf3.png").string());
  const CommandResult w =
      testing::RunTool("index-vocab", "--db " + (mnt / "objects.db").string() + " --rebuild");
  testing::RunShell("umount " + mnt.string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Names(ReadJsonFile(out_.path() / "ro" / "graf3" / "hypotheses.json"))[0], "graffiti");
  EXPECT_NE(w.exit_code, 0);
  EXPECT_NE(w.err.find("objects.db"), std::string::npos) << w.err;
}

TEST_F(Recognition, BadPhotosFailAloneAndBlankPhotosHaveNoHypotheses) {
  fs::create_directories(out_ / "images");
  fs::copy_file(testing::SampleData("real/graf3.png"), out_ / "images" / "good.png");
  WriteFileAtomic(out_ / "images" / "broken.png", "not a picture");
  cv::imwrite((out_ / "images" / "blank.png").string(),
              cv::Mat(200, 300, CV_8UC1, cv::Scalar(128)));
  const CommandResult r = Recognize((out_ / "images").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("broken.png"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 of 3 photo(s) failed"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out_.path() / "broken"));
  EXPECT_EQ(Names(Hypotheses("good"))[0], "graffiti");
  const Json blank = Hypotheses("blank");
  EXPECT_EQ(blank["num_features"], 0);
  EXPECT_TRUE(blank["hypotheses"].empty());
  EXPECT_NE(r.err.find("blank.png: no features found"), std::string::npos) << r.err;
  EXPECT_NE(Recognize((out_ / "nothing-here").string()).exit_code, 0);
}

TEST_F(Recognition, DatabaseWithoutCurrentIndexSaysToRunIndexVocab) {
  const fs::path copy = out_ / "copy.db";
  {
    // A database with objects but no index.
    ObjectDatabase source(Db(), ObjectDatabase::Mode::kReadOnly);
    ObjectDatabase db(copy, ObjectDatabase::Mode::kCreate);
    db.PutObject(source.LoadEntry("box"));
  }
  const std::string photo = testing::SampleData("real/graf3.png").string();
  CommandResult r = Recognize(photo, copy);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no recognition index; run 'index-vocab --db"), std::string::npos) << r.err;

  ASSERT_EQ(testing::RunTool("index-vocab", "-q --db " + copy.string()).exit_code, 0);
  EXPECT_EQ(Recognize(photo, copy).exit_code, 0);
  {
    ObjectDatabase db(copy, ObjectDatabase::Mode::kReadWrite);
    db.connection_for_tests().Exec("UPDATE vocab_tree SET format_version = 0");
  }
  const std::string before = testing::FileBytes(copy);
  r = Recognize(photo, copy);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("format version 0"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("index-vocab --db " + copy.string() + " --rebuild"), std::string::npos)
      << r.err;
  EXPECT_EQ(testing::FileBytes(copy), before);
  // --add retrains an index of an older format.
  r = testing::RunTool("index-vocab", "--db " + copy.string() + " --add");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("trained a tree"), std::string::npos) << r.err;
  EXPECT_EQ(Recognize(photo, copy).exit_code, 0);
}

TEST(RecognitionTools, HelpAndUsage) {
  for (const char* tool : {"index-vocab", "recognize"}) {
    const CommandResult help = testing::RunTool(tool, "--help");
    EXPECT_EQ(help.exit_code, 0) << tool;
    EXPECT_NE(help.out.find("--db"), std::string::npos) << tool;
    EXPECT_EQ(testing::RunTool(tool, "--no-such-option").exit_code, 2) << tool;
  }
  EXPECT_EQ(testing::RunTool("index-vocab", "--db x.db --add --rebuild").exit_code, 2);
}

TEST_F(Recognition, StaleOrMissingIndexFileIsRefusedWithTheCommandThatFixesIt) {
  const fs::path db = out_.path() / "copy.db", index = out_.path() / "copy.db.rindex";
  fs::copy_file(Db(), db);
  const fs::path photo = testing::SampleData("real/graf3.png");
  CommandResult r = Recognize("-q " + photo.string(), db);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("no recognition index file"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("index-vocab --db " + db.string()), std::string::npos) << r.err;
  // index-vocab rebuilds a lost file from the database without quantizing anything.
  r = testing::RunTool("index-vocab", "--db " + db.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("0 object(s) indexed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("written"), std::string::npos) << r.err;
  ASSERT_EQ(Recognize("-q " + photo.string(), db).exit_code, 0);
  // A copy of a database shares its index; once retrained, the original's file is foreign.
  ASSERT_EQ(testing::RunTool("index-vocab", "-q --db " + db.string() + " --rebuild").exit_code, 0);
  fs::copy_file(DefaultIndexFile(), index, fs::copy_options::overwrite_existing);
  r = Recognize("-q " + photo.string(), db);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("another state"), std::string::npos) << r.err;
  ASSERT_EQ(testing::RunTool("index-vocab", "-q --db " + db.string()).exit_code, 0);
  // Removing an object makes the file stale until index-vocab runs.
  ASSERT_EQ(testing::RunTool("objectdb", "-q --db " + db.string() + " remove sudoku").exit_code, 0);
  r = Recognize("-q " + photo.string(), db);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("another state"), std::string::npos) << r.err;
  ASSERT_EQ(testing::RunTool("index-vocab", "-q --db " + db.string()).exit_code, 0);
  r = Recognize("-q --force " + photo.string(), db);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Names(Hypotheses("graf3"))[0], "graffiti");
}

TEST_F(Recognition, KillingAnIndexRebuildLeavesAWorkingDatabaseAndIndex) {
  const fs::path db = out_.path() / "killed.db";
  const fs::path photo = testing::SampleData("real/graf3.png");
  for (const char* delay : {"0.02", "0.1", "0.2", "0.4"}) {
    fs::copy_file(Db(), db, fs::copy_options::overwrite_existing);
    fs::copy_file(DefaultIndexFile(), out_.path() / "killed.db.rindex",
                  fs::copy_options::overwrite_existing);
    ASSERT_EQ(testing::RunTool("index-vocab", "-q --db " + db.string()).exit_code, 0);
    testing::RunShell("(" + (testing::BinDir() / "index-vocab").string() + " -q --db " +
                      db.string() + " --rebuild --max-training 100000 & pid=$!; sleep " + delay +
                      "; kill -9 $pid; wait) 2>/dev/null");
    CommandResult r = testing::RunTool("objectdb", "--db " + db.string() + " check");
    EXPECT_EQ(r.exit_code, 0) << "killed after " << delay << " s: " << r.out << r.err;
    // Either the old index still matches the database, or it is refused as stale; one
    // index-vocab run brings it back in every case.
    r = Recognize("-q --force " + photo.string(), db);
    if (r.exit_code != 0) {
      EXPECT_NE(r.err.find("index-vocab"), std::string::npos) << r.err;
      ASSERT_EQ(testing::RunTool("index-vocab", "-q --db " + db.string()).exit_code, 0);
      r = Recognize("-q --force " + photo.string(), db);
    }
    ASSERT_EQ(r.exit_code, 0) << "killed after " << delay << " s: " << r.err;
    EXPECT_EQ(Names(Hypotheses("graf3"))[0], "graffiti");
  }
}

// recognize while the same database is re-ingested (every object changed): each run either
// finds the object (the index matches the database it reads) or is refused saying the
// database changed since its index; never an empty result that looks complete.
TEST_F(Recognition, DuringAReIngestARunFindsTheObjectsOrSaysTheIndexIsBehind) {
  const fs::path dir = out_.path() / "reingest";
  fs::create_directories(dir);
  ASSERT_EQ(testing::RunShell("cp -a " + (shared_ / "objects").string() + " " +
                              (shared_ / "work").string() + " " + Db().string() + " " +
                              DefaultIndexFile().string() + " " + dir.string())
                .exit_code,
            0);
  for (const char* name : {"box", "graffiti", "sudoku"}) {
    const fs::path manifest = dir / "objects" / name / "object.json";
    Json j = ReadJsonFile(manifest);
    j["material"] = "plastic";
    WriteFileAtomic(manifest, j.dump(2));
  }
  const fs::path done = dir / "ingest.done";
  testing::RunShell("(" + testing::PipelineCommand("ingest.mk") +
                    " OBJECTS=" + (dir / "objects").string() +
                    " DB=" + (dir / "objects.db").string() + " WORK=" + (dir / "work").string() +
                    " >/dev/null 2>&1; touch " + done.string() + ") &");
  const fs::path photo = testing::SampleData("real/graf3.png");
  int found = 0, refused = 0;
  while (!fs::exists(done) || found + refused == 0) {
    const CommandResult r = Recognize("-q --force " + photo.string(), dir / "objects.db");
    if (r.exit_code == 0) {
      ++found;
      EXPECT_EQ(Names(Hypotheses("graf3")).at(0), "graffiti");
    } else {
      ++refused;
      EXPECT_NE(r.err.find("objects changed since (an ingest is running"), std::string::npos)
          << r.err;
    }
  }
  std::printf("recognize during a re-ingest: %d run(s) found the object, %d refused\n", found,
              refused);
  ObjectDatabase db(dir / "objects.db", ObjectDatabase::Mode::kReadOnly);
  EXPECT_EQ(db.GetObject("graffiti").material, "plastic");
  const CommandResult after = Recognize("-q --force " + photo.string(), dir / "objects.db");
  ASSERT_EQ(after.exit_code, 0) << after.err;
  EXPECT_EQ(Names(Hypotheses("graf3")).at(0), "graffiti");
}

}  // namespace
}  // namespace defrecon
