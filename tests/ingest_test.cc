// Ingestion end to end: the real tools and pipeline on real photos, and every kind of bad
// input refused with a message naming file and field, a non-zero exit, the database unchanged.
#include <gtest/gtest.h>

#include <fstream>

#include "objectdb/object_database.h"
#include "objectdb/sqlite.h"
#include "testing.h"
#include "util/files.h"

namespace defrecon {
namespace {

using testing::CommandResult;

std::string IngestCommand(const fs::path& objects, const fs::path& dir) {
  return testing::PipelineCommand("ingest.mk") + " OBJECTS=" + objects.string() +
         " DB=" + (dir / "objects.db").string() + " WORK=" + (dir / "work").string();
}

// The database of the good object "box" that the refusal cases start from.
void PrepareBoxDatabase(const fs::path& dir) {
  fs::create_directories(dir / "objects" / "box");
  for (const char* f : {"box.png", "object.json"})
    fs::copy_file(testing::SampleData("objects/box") / f, dir / "objects" / "box" / f);
  testing::SaveResult(dir, "ingest", testing::RunShell(IngestCommand(dir / "objects", dir)));
}

TEST(IngestSharedSetup, Prepare) {
  const CommandResult r =
      testing::LoadResult(testing::SharedSetup::Prepare("ingest", PrepareBoxDatabase), "ingest");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

class Ingest : public ::testing::Test {
 protected:
  void SetUp() override {
    objects_ = tmp_ / "objects";
    fs::create_directories(objects_ / "box");
    fs::copy_file(testing::SampleData("objects/box/box.png"), objects_ / "box" / "box.png");
    fs::copy_file(testing::SampleData("objects/box/object.json"), objects_ / "box" / "object.json");
    db_ = tmp_ / "objects.db";
  }

  CommandResult Pipeline(const fs::path& objects) const {
    return testing::RunShell(IngestCommand(objects, tmp_.path()));
  }

  // A folder holding one object "bad" with this manifest and, optionally, a photo.
  fs::path BadObject(const std::string& manifest, const std::string& photo_bytes = "",
                     const std::string& photo_name = "bad.png") {
    const fs::path dir = tmp_ / ("bad_objects_" + std::to_string(counter_++)) / "bad";
    fs::create_directories(dir);
    WriteFileAtomic(dir / "object.json", manifest);
    if (!photo_bytes.empty()) WriteFileAtomic(dir / photo_name, photo_bytes);
    return dir;
  }

  // Starts from the database of the good object (a copy of the shared one, times kept), runs
  // `bad` through the pipeline and checks the refusal.
  void ExpectRefused(const fs::path& bad_object_dir, const std::string& expected_message) {
    const fs::path shared = testing::SharedSetup::Get("ingest", PrepareBoxDatabase);
    ASSERT_EQ(testing::LoadResult(shared, "ingest").exit_code, 0);
    for (const char* stale : {"work", "objects.db-wal", "objects.db-shm"})
      fs::remove_all(tmp_ / stale);
    ASSERT_EQ(testing::RunShell("cp -a " + (shared / "objects.db").string() + " " +
                                (shared / "work").string() + " " + tmp_.path().string())
                  .exit_code,
              0);
    const std::string before = testing::FileBytes(db_);
    const CommandResult r = Pipeline(bad_object_dir.parent_path());
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.err.find(expected_message), std::string::npos) << r.err;
    EXPECT_EQ(testing::FileBytes(db_), before) << "the database changed";
    EXPECT_FALSE(fs::exists(tmp_ / "work" / "bad" / "template.json"));
  }

  testing::TempDir tmp_;
  fs::path objects_, db_;
  int counter_ = 0;
};

std::string Photo(const std::string& sample) {
  return testing::FileBytes(testing::SampleData(sample));
}

// Object folders whose names are not object names (a space, '$', capitals: make cannot hold
// some, the object-name rule refuses all) are named at the end of every run; the good
// objects go in.
TEST_F(Ingest, FoldersThatAreNotObjectNamesAreRefusedByNameAndBlockNothing) {
  for (const char* bad : {"a b", "c$d", "Upper"}) {
    fs::create_directories(objects_ / bad);
    fs::copy_file(testing::SampleData("objects/box/box.png"), objects_ / bad / "box.png");
    fs::copy_file(testing::SampleData("objects/box/object.json"), objects_ / bad / "object.json");
  }
  for (int run = 0; run < 2; ++run) {
    const CommandResult r = Pipeline(objects_);
    EXPECT_NE(r.exit_code, 0) << run;
    for (const char* bad : {"a b", "c$d", "Upper"})
      EXPECT_NE(r.err.find((objects_ / bad).string() + ": not an object name"), std::string::npos)
          << bad << ": " << r.err;
    EXPECT_NE(r.err.find("3 object folder(s) refused"), std::string::npos) << r.err;
  }
  const CommandResult list = testing::RunTool("objectdb", "--db " + db_.string() + " list");
  EXPECT_NE(list.out.find("box"), std::string::npos) << list.out;
  EXPECT_EQ(list.out.find("Upper"), std::string::npos) << list.out;
}

TEST_F(Ingest, BuildsTheDatabaseAndIsIncremental) {
  fs::create_directories(objects_ / "graffiti");
  fs::copy_file(testing::SampleData("objects/graffiti/graf1.png"),
                objects_ / "graffiti" / "graf1.png");
  fs::copy_file(testing::SampleData("objects/graffiti/object.json"),
                objects_ / "graffiti" / "object.json");
  CommandResult r = Pipeline(objects_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::RunTool("objectdb", "--db " + db_.string() + " list");
  EXPECT_NE(r.out.find("box"), std::string::npos);
  EXPECT_NE(r.out.find("graffiti"), std::string::npos);
  EXPECT_EQ(testing::RunTool("objectdb", "--db " + db_.string() + " check").exit_code, 0);

  // A second run does nothing.
  r = Pipeline(objects_);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("Nothing to be done"), std::string::npos) << r.out;

  // Touching one photo re-checks that object only; unchanged contents are not rebuilt.
  const std::string created =
      ObjectDatabase(db_, ObjectDatabase::Mode::kReadOnly).GetObject("graffiti").created_at;
  fs::last_write_time(objects_ / "box" / "box.png",
                      fs::file_time_type::clock::now() + std::chrono::seconds(2));
  r = Pipeline(objects_);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("sfm-template"), std::string::npos);
  EXPECT_NE(r.out.find("objects/box"), std::string::npos);
  EXPECT_EQ(r.out.find("graffiti"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("mesh-and-flatten"), std::string::npos) << r.out;

  // Changing a manifest's contents (material, deformation model) redoes that object, and the
  // database is updated.
  std::string manifest = testing::FileBytes(objects_ / "box" / "object.json");
  manifest.replace(manifest.find("cardboard"), 9, "plastic");
  manifest.replace(manifest.find("\"rigid\""), 7, "\"extensible\", \"stiffness\": 30");
  WriteFileAtomic(objects_ / "box" / "object.json", manifest);
  fs::last_write_time(objects_ / "box" / "object.json",
                      fs::file_time_type::clock::now() + std::chrono::seconds(4));
  r = Pipeline(objects_);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("mesh-and-flatten"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("graffiti"), std::string::npos) << r.out;
  ObjectDatabase db(db_, ObjectDatabase::Mode::kReadOnly);
  EXPECT_EQ(db.GetObject("box").material, "plastic");
  EXPECT_EQ(db.GetObject("box").deformation.stiffness, 30.0);
  EXPECT_EQ(db.GetObject("graffiti").created_at, created);
  r = testing::RunTool("objectdb", "--db " + db_.string() + " show box");
  EXPECT_NE(r.out.find(R"("deformation": "extensible")"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("stiffness": 30.0)"), std::string::npos) << r.out;
}

TEST_F(Ingest, ADeletedObjectFolderLeavesTheDatabase) {
  fs::create_directories(objects_ / "sudoku");
  for (const auto& f : fs::directory_iterator(testing::SampleData("objects/sudoku")))
    fs::copy_file(f.path(), objects_ / "sudoku" / f.path().filename());
  ASSERT_EQ(Pipeline(objects_).exit_code, 0);
  const std::string db = "--db " + db_.string();
  // A dry run and a folder without object folders change nothing.
  const std::string before = testing::FileBytes(db_);
  fs::remove_all(objects_ / "sudoku");
  CommandResult r = testing::RunTool("objectdb", db + " prune --dry-run " + objects_.string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("would remove sudoku"), std::string::npos) << r.err;
  fs::create_directories(tmp_ / "empty");
  r = testing::RunTool("objectdb", db + " prune " + (tmp_ / "empty").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("refusing to remove all 2 objects"), std::string::npos) << r.err;
  r = testing::RunTool("objectdb", db + " prune " + (tmp_ / "missing").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("not a folder"), std::string::npos) << r.err;
  EXPECT_EQ(testing::FileBytes(db_), before);
  // The pipeline prunes and re-indexes.
  r = Pipeline(objects_);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("prune"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("index-vocab"), std::string::npos) << r.out;
  ObjectDatabase after(db_, ObjectDatabase::Mode::kReadOnly);
  EXPECT_FALSE(after.FindObject("sudoku"));
  EXPECT_TRUE(after.FindObject("box"));
  EXPECT_EQ(testing::RunTool("objectdb", db + " check").exit_code, 0);
  EXPECT_NE(Pipeline(objects_).out.find("Nothing to be done"), std::string::npos);
}

TEST_F(Ingest, ExportWritesPlyAndTexturedObj) {
  ASSERT_EQ(Pipeline(objects_).exit_code, 0);
  const CommandResult r = testing::RunTool(
      "objectdb", "--db " + db_.string() + " export box -o " + (tmp_ / "exp").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string ply = testing::FileBytes(tmp_ / "exp" / "box.ply");
  EXPECT_NE(ply.find("property float u"), std::string::npos);
  EXPECT_NE(ply.find("property list uchar int vertex_indices"), std::string::npos);
  const std::string obj = testing::FileBytes(tmp_ / "exp" / "box.obj");
  EXPECT_NE(obj.find("mtllib box.mtl"), std::string::npos);
  EXPECT_NE(testing::FileBytes(tmp_ / "exp" / "box.mtl").find("map_Kd box_texture.jpg"),
            std::string::npos);
  EXPECT_TRUE(fs::file_size(tmp_ / "exp" / "box_texture.jpg") > 1000);
  // show and remove
  EXPECT_NE(
      testing::RunTool("objectdb", "--db " + db_.string() + " show box").out.find("\"features\""),
      std::string::npos);
  EXPECT_EQ(testing::RunTool("objectdb", "--db " + db_.string() + " remove box").exit_code, 0);
  const CommandResult gone = testing::RunTool("objectdb", "--db " + db_.string() + " show box");
  EXPECT_EQ(gone.exit_code, 1);
  EXPECT_NE(gone.err.find("object box: no such object"), std::string::npos) << gone.err;
}

TEST_F(Ingest, MissingManifestField) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "images": ["bad.png"],
                              "size_mm": [100, 100]})",
                          Photo("objects/box/box.png")),
                "bad/object.json: material: missing required field");
}

TEST_F(Ingest, MistypedManifestField) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "material": "paper",
                              "images": ["bad.png"], "size_mm": "100x100"})",
                          Photo("objects/box/box.png")),
                "bad/object.json: size_mm: expected an array of 2 numbers");
}

TEST_F(Ingest, UnknownKind) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "rigid", "material": "paper",
                              "images": ["bad.png"], "size_mm": [100, 100]})",
                          Photo("objects/box/box.png")),
                "bad/object.json: kind: expected \"developable\" or \"non-developable\"");
}

TEST_F(Ingest, ExtensibleWithoutItsStiffness) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "material": "rubber",
                              "deformation": "extensible", "images": ["bad.png"],
                              "size_mm": [100, 100]})",
                          Photo("objects/box/box.png")),
                "bad/object.json: stiffness: required for \"deformation\": \"extensible\"");
}

TEST_F(Ingest, UnreadablePhoto) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "material": "paper",
                              "images": ["bad.png"], "size_mm": [100, 100]})",
                          "this is not a PNG file"),
                "bad/bad.png: not a JPEG, PNG or TIFF image");
}

// Images must lie inside the object folder: a manifest naming another folder's photo, or an
// absolute path, is refused naming the field.
TEST_F(Ingest, ImagesOutsideTheObjectFolderAreRefused) {
  for (const char* image : {"../box/box.png", "/etc/hostname", "sub/../../x.png"})
    ExpectRefused(
        BadObject(
            std::string(
                R"({"name": "bad", "kind": "developable", "material": "paper", "images": [")") +
            image + R"("], "size_mm": [100, 100]})"),
        "bad/object.json: images[0]");
}

TEST_F(Ingest, EmptyPhoto) {
  const fs::path dir = BadObject(R"({"name": "bad", "kind": "developable", "material": "paper",
                                     "images": ["bad.png"], "size_mm": [100, 100]})");
  std::ofstream(dir / "bad.png").close();
  ExpectRefused(dir, "bad/bad.png: empty file");
}

TEST_F(Ingest, MissingPhoto) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "material": "paper",
                              "images": ["nothere.png"], "size_mm": [100, 100]})"),
                "bad/object.json: images[0]: no such file");
}

TEST_F(Ingest, CornersNotAConvexQuadrilateral) {
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "material": "paper",
                              "images": ["bad.png"], "size_mm": [100, 100],
                              "corners_px": [[10, 10], [300, 10], [20, 200], [300, 200]]})",
                          Photo("objects/box/box.png")),
                "bad/object.json: corners_px: expected a convex quadrilateral");
}

TEST_F(Ingest, PhotoWithTooFewFeatures) {
  // A real photo region with almost no texture: a 64x64 crop of flat background, upscaled.
  ExpectRefused(BadObject(R"({"name": "bad", "kind": "developable", "material": "paper",
                              "images": ["bad.png"], "size_mm": [100, 100],
                              "corners_px": [[0, 0], [40, 0], [40, 40], [0, 40]]})",
                          Photo("objects/sudoku/sudoku.png")),
                "bad/bad.png: features: too few features");
}

TEST_F(Ingest, NameDiffersFromFolder) {
  ExpectRefused(BadObject(R"({"name": "other", "kind": "developable", "material": "paper",
                              "images": ["bad.png"], "size_mm": [100, 100]})",
                          Photo("objects/box/box.png")),
                "bad/object.json: name: \"other\" differs from its folder's name \"bad\"");
}

TEST_F(Ingest, DatabaseOfANewerSchemaVersion) {
  ASSERT_EQ(Pipeline(objects_).exit_code, 0);
  ObjectDatabase(db_, ObjectDatabase::Mode::kReadWrite)
      .connection_for_tests()
      .Exec("PRAGMA user_version = 7");
  const std::string before = testing::FileBytes(db_);
  fs::remove_all(tmp_ / "work");
  const CommandResult r = Pipeline(objects_);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("objects.db: schema version: 7 is newer than this defrecon reads"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(testing::FileBytes(db_), before);
  const CommandResult check = testing::RunTool("objectdb", "--db " + db_.string() + " check");
  EXPECT_EQ(check.exit_code, 1);
  EXPECT_NE(check.err.find("schema version: 7"), std::string::npos) << check.err;
}

TEST_F(Ingest, FileThatIsNotASqliteDatabase) {
  WriteFileAtomic(db_, testing::FileBytes(testing::SampleData("objects/box/object.json")) +
                           std::string(2048, ' '));
  const std::string before = testing::FileBytes(db_);
  const CommandResult r = Pipeline(objects_);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("objects.db: not a SQLite database"), std::string::npos) << r.err;
  EXPECT_EQ(testing::FileBytes(db_), before);
  for (const char* sub : {"list", "check", "show box", "remove box"}) {
    const CommandResult c = testing::RunTool("objectdb", "--db " + db_.string() + " " + sub);
    EXPECT_EQ(c.exit_code, 1) << sub;
    EXPECT_NE(c.err.find("not a SQLite database"), std::string::npos) << sub << ": " << c.err;
  }
  EXPECT_EQ(testing::FileBytes(db_), before);
}

TEST(Tools, HelpAndVersionEverywhere) {
  for (const char* tool : {"objectdb", "sfm-template", "mesh-and-flatten"}) {
    const CommandResult help = testing::RunTool(tool, "--help");
    EXPECT_EQ(help.exit_code, 0) << tool;
    EXPECT_NE(help.out.find("--quiet"), std::string::npos) << tool;
    const CommandResult version = testing::RunTool(tool, "--version");
    EXPECT_EQ(version.exit_code, 0) << tool;
    EXPECT_NE(version.out.find("defrecon"), std::string::npos) << tool;
    EXPECT_EQ(testing::RunTool(tool, "--no-such-option").exit_code, 2) << tool;
  }
}

}  // namespace
}  // namespace defrecon
