#include "objectdb/object_database.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "objectdb/sqlite.h"
#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

ObjectEntry MakeEntry(const std::string& name, int num_features, bool with_metric) {
  ObjectEntry e;
  e.record.name = name;
  e.record.kind = with_metric ? ObjectKind::kNonDevelopable : ObjectKind::kDevelopable;
  e.record.material = "paper";
  if (with_metric) {
    e.record.deformation = {DeformationKind::kExtensible, 20.0};
    e.record.extent_mm = 250;
  } else {
    e.record.width_mm = 300;
    e.record.height_mm = 200;
  }
  e.record.notes = "note";
  e.record.manifest = R"({"name":")" + name + R"("})";
  e.record.sources = {{"a.png", std::string(64, 'a')}, {"object.json", std::string(64, 'b')}};
  e.mesh = MakeGridMesh(300, 200, 50);
  for (auto& v : e.mesh.vertices) v.z() = 0.01f * v.x();
  if (with_metric) {
    for (size_t f = 0; f < e.mesh.faces.size(); ++f)
      e.face_metric.emplace_back(1.0f + f, 0.1f, 2.0f);
  }
  e.features.descriptors.resize(num_features, kDescriptorDim);
  for (int i = 0; i < num_features; ++i) {
    e.features.keypoints.push_back({1.5f * i, 2.5f * i, 3.0f, 0.25f * i});
    e.features.points.emplace_back(1.5f * i, 2.5f * i, 0.5f);
    e.features.locations.push_back({i % 10, Eigen::Vector3f(0.2f, 0.3f, 0.5f)});
    for (int k = 0; k < kDescriptorDim; ++k)
      e.features.descriptors(i, k) = uint8_t((i * 7 + k) % 256);
  }
  ObjectTexture t;
  t.format = "png";
  t.width = 30;
  t.height = 20;
  t.px_per_mm = 0.1;
  t.data = {1, 2, 3, 4, 5};
  e.texture = t;
  return e;
}

TEST(ObjectDatabase, RoundTripOfEveryTable) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  const ObjectEntry in = MakeEntry("poster", 37, true);
  const int64_t id = db.PutObject(in);
  db.WriteTransaction([&] {
    SqliteStatement s(db.connection_for_tests(),
                      "INSERT INTO vocab_tree VALUES (1, 1, '{}', 'now', x'0102')");
    s.Run();
    SqliteStatement w(db.connection_for_tests(), "INSERT INTO object_words VALUES (?, 1, x'03')");
    w.Bind(1, id).Run();
  });

  const ObjectEntry out = db.LoadEntry("poster");
  EXPECT_EQ(out.record.id, id);
  EXPECT_EQ(out.record.kind, ObjectKind::kNonDevelopable);
  EXPECT_EQ(out.record.material, "paper");
  EXPECT_EQ(out.record.deformation.kind, DeformationKind::kExtensible);
  EXPECT_EQ(out.record.deformation.stiffness, 20.0);
  EXPECT_EQ(out.record.extent_mm, 250);
  EXPECT_FALSE(out.record.width_mm.has_value());
  EXPECT_EQ(out.record.notes, "note");
  EXPECT_EQ(out.record.manifest, in.record.manifest);
  EXPECT_FALSE(out.record.created_at.empty());
  ASSERT_EQ(out.record.sources.size(), 2u);
  EXPECT_EQ(out.record.sources[1].path, "object.json");
  EXPECT_EQ(out.record.sources[1].sha256, std::string(64, 'b'));

  ASSERT_EQ(out.features.size(), 37u);
  EXPECT_EQ(out.features.descriptors, in.features.descriptors);
  for (size_t i = 0; i < 37; ++i) {
    EXPECT_EQ(out.features.keypoints[i].y, in.features.keypoints[i].y);
    EXPECT_EQ(out.features.keypoints[i].orientation, in.features.keypoints[i].orientation);
    EXPECT_EQ(out.features.points[i], in.features.points[i]);
    EXPECT_EQ(out.features.locations[i].face, in.features.locations[i].face);
    EXPECT_EQ(out.features.locations[i].barycentric, in.features.locations[i].barycentric);
  }
  EXPECT_EQ(out.mesh.vertices, in.mesh.vertices);
  EXPECT_EQ(out.mesh.uv, in.mesh.uv);
  EXPECT_EQ(out.mesh.faces, in.mesh.faces);
  EXPECT_EQ(out.face_metric, in.face_metric);
  ASSERT_TRUE(out.texture.has_value());
  EXPECT_EQ(out.texture->data, in.texture->data);
  EXPECT_EQ(out.texture->width, 30);
  EXPECT_DOUBLE_EQ(out.texture->px_per_mm, 0.1);
  EXPECT_TRUE(db.Check().empty());

  // Removing cascades to every table, the recognition index included.
  EXPECT_TRUE(db.RemoveObject("poster"));
  EXPECT_FALSE(db.RemoveObject("poster"));
  for (const char* table : {"source_files", "features", "meshes", "textures", "object_words"}) {
    SqliteStatement s(db.connection_for_tests(), std::string("SELECT count(*) FROM ") + table);
    ASSERT_TRUE(s.Step());
    EXPECT_EQ(s.Int(0), 0) << table;
  }
}

TEST(ObjectDatabase, DevelopableHasIdentityMetricAndSize) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  db.PutObject(MakeEntry("sheet", 3, false));
  const ObjectEntry out = db.LoadEntry("sheet");
  EXPECT_TRUE(out.face_metric.empty());
  EXPECT_EQ(out.record.width_mm, 300);
  EXPECT_EQ(out.record.height_mm, 200);
  EXPECT_EQ(out.record.deformation.kind, DeformationKind::kIsometric);
  EXPECT_EQ(out.record.deformation.stiffness, std::nullopt);
}

TEST(ObjectDatabase, PutReplacesAnObjectOfTheSameName) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  db.PutObject(MakeEntry("a", 10, false));
  db.PutObject(MakeEntry("b", 5, false));
  db.PutObject(MakeEntry("a", 20, false));
  const auto list = db.ListObjects();
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(db.LoadFeatures(db.GetObject("a").id).size(), 20u);
  SqliteStatement s(db.connection_for_tests(), "SELECT count(*) FROM features");
  ASSERT_TRUE(s.Step());
  EXPECT_EQ(s.Int(0), 2);
}

TEST(ObjectDatabase, FailureInsideAWriteRollsBack) {
  testing::TempDir dir;
  const auto path = dir / "o.db";
  {
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    db.PutObject(MakeEntry("a", 10, false));
    // A failure after some statements of the transaction have run.
    EXPECT_THROW(db.WriteTransaction([&] {
      SqliteStatement del(db.connection_for_tests(), "DELETE FROM objects");
      del.Run();
      throw Error("failed half way");
    }),
                 Error);
    // A malformed entry is refused before anything is written.
    ObjectEntry bad = MakeEntry("a", 3, false);
    bad.features.locations.pop_back();
    EXPECT_THROW(db.PutObject(bad), Error);
    ASSERT_EQ(db.ListObjects().size(), 1u);
    EXPECT_EQ(db.LoadFeatures(db.GetObject("a").id).size(), 10u);
  }
  // Also visible to a new connection.
  ObjectDatabase again(path, ObjectDatabase::Mode::kReadOnly);
  EXPECT_EQ(again.LoadFeatures(again.GetObject("a").id).size(), 10u);
}

TEST(ObjectDatabase, SqlErrorMidWayRollsBackEverything) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  db.PutObject(MakeEntry("a", 10, false));
  EXPECT_THROW(db.WriteTransaction([&] {
    SqliteStatement del(db.connection_for_tests(), "DELETE FROM features");
    del.Run();
    SqliteStatement bad(db.connection_for_tests(),
                        "INSERT INTO objects (name, kind, manifest, created_at) "
                        "VALUES ('x', 'liquid', '{}', 'now')");
    bad.Run();  // CHECK constraint on kind
  }),
               Error);
  EXPECT_EQ(db.LoadFeatures(db.GetObject("a").id).size(), 10u);
  EXPECT_EQ(db.ListObjects().size(), 1u);
}

TEST(ObjectDatabase, SchemaVersionIsTheSqlFilesPragma) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  EXPECT_EQ(db.SchemaVersion(), kObjectDbSchemaVersion);
}

TEST(ObjectDatabase, NewerSchemaIsRefusedAndLeftUnchanged) {
  testing::TempDir dir;
  const auto path = dir / "o.db";
  {
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    db.connection_for_tests().Exec("PRAGMA user_version = 99");
  }
  const std::string before = testing::FileBytes(path);
  for (auto mode : {ObjectDatabase::Mode::kReadOnly, ObjectDatabase::Mode::kReadWrite,
                    ObjectDatabase::Mode::kCreate}) {
    try {
      ObjectDatabase db(path, mode);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("o.db: schema version: 99 is newer"), std::string::npos) << m;
    }
  }
  EXPECT_EQ(testing::FileBytes(path), before);
}

TEST(ObjectDatabase, NotASqliteFileIsRefusedAndLeftUnchanged) {
  testing::TempDir dir;
  const auto path = dir / "o.db";
  WriteFileAtomic(path, std::string(4096, 'x'));
  const std::string before = testing::FileBytes(path);
  testing::ExpectError([&] { ObjectDatabase db(path, ObjectDatabase::Mode::kCreate); },
                       "not a SQLite database");
  EXPECT_EQ(testing::FileBytes(path), before);
}

TEST(ObjectDatabase, MissingDatabaseIsNotCreatedUnlessAsked) {
  testing::TempDir dir;
  EXPECT_THROW(ObjectDatabase(dir / "none.db", ObjectDatabase::Mode::kReadOnly), Error);
  EXPECT_THROW(ObjectDatabase(dir / "none.db", ObjectDatabase::Mode::kReadWrite), Error);
  EXPECT_FALSE(fs::exists(dir / "none.db"));
}

// make -j runs several mesh-and-flatten on a database none of them has created yet.
TEST(ObjectDatabase, ConcurrentCreatorsOfANewDatabaseAllSucceed) {
  testing::TempDir dir;
  constexpr int kWriters = 4;
  for (int round = 0; round < 20; ++round) {
    const fs::path path = dir / ("new_" + std::to_string(round) + ".db");
    std::atomic<int> ready{0};
    std::vector<std::string> errors(kWriters);
    std::vector<std::thread> writers;
    for (int w = 0; w < kWriters; ++w)
      writers.emplace_back([&, w] {
        ++ready;
        while (ready < kWriters) std::this_thread::yield();
        try {
          ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
          db.PutObject(MakeEntry("object" + std::to_string(w), 3, false));
        } catch (const std::exception& e) {
          errors[w] = e.what();
        }
      });
    for (std::thread& t : writers) t.join();
    for (const std::string& e : errors) ASSERT_EQ(e, "") << "round " << round;
    EXPECT_EQ(ObjectDatabase(path, ObjectDatabase::Mode::kReadOnly).ListObjects().size(),
              static_cast<size_t>(kWriters));
  }
}

TEST(ObjectDatabase, MigrationsApplyInOrderAndAFailedOneLeavesTheOldVersion) {
  testing::TempDir dir;
  const auto path = dir / "o.db";
  const int v = kObjectDbSchemaVersion;
  {
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    db.PutObject(MakeEntry("a", 4, false));
  }
  const auto set_version = [](int n) { return "PRAGMA user_version = " + std::to_string(n) + ";"; };
  const std::vector<Migration> broken = {
      {v, "ALTER TABLE objects ADD COLUMN colour TEXT; " + set_version(v + 1)},
      {v + 1, "ALTER TABLE no_such_table ADD COLUMN x TEXT; " + set_version(v + 2)}};
  EXPECT_THROW(ObjectDatabase(path, ObjectDatabase::Mode::kReadWrite, broken, v + 2), Error);
  {
    // The first step committed on its own; the failed second left its version intact.
    ObjectDatabase db(path, ObjectDatabase::Mode::kReadWrite, broken, v + 1);
    EXPECT_EQ(db.SchemaVersion(), v + 1);
    EXPECT_EQ(db.ListObjects().size(), 1u);
  }
  const std::vector<Migration> good = {
      {v + 1, "CREATE TABLE extra (x INTEGER); " + set_version(v + 2)}};
  ObjectDatabase db(path, ObjectDatabase::Mode::kReadWrite, good, v + 2);
  EXPECT_EQ(db.SchemaVersion(), v + 2);
  // Read-only opening of an older database asks for an upgrade instead of migrating.
  EXPECT_THROW(ObjectDatabase(path, ObjectDatabase::Mode::kReadOnly, good, v + 3), Error);
}

// Takes a database of the current version back to version 2's objects table (a unit-less
// stiffness column, no deformation_params), as 002_to_003.sql found it.
void MakeVersionTwo(ObjectDatabase& db) {
  db.connection_for_tests().Exec(
      "ALTER TABLE objects ADD COLUMN stiffness REAL; "
      "ALTER TABLE objects DROP COLUMN deformation_params; PRAGMA user_version = 2;");
}

// Version 2 had stiffness without a unit or a reader, and only isometric objects: migrated,
// the deformation parameters move into deformation_params and the old column goes.
TEST(ObjectDatabase, VersionTwoDatabaseGainsDeformationParameters) {
  testing::TempDir dir;
  const auto path = dir / "o.db";
  {
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    db.PutObject(MakeEntry("paper", 4, false));
    db.PutObject(MakeEntry("rubber", 4, false));
    MakeVersionTwo(db);
    db.connection_for_tests().Exec(
        "UPDATE objects SET stiffness = 0.1 WHERE name = 'paper';"
        "UPDATE objects SET deformation = 'extensible', stiffness = 30 WHERE name = 'rubber'");
  }
  ObjectDatabase db(path, ObjectDatabase::Mode::kReadWrite);
  EXPECT_EQ(db.SchemaVersion(), 3);
  const ObjectRecord paper = *db.FindObject("paper"), rubber = *db.FindObject("rubber");
  EXPECT_EQ(paper.deformation.kind, DeformationKind::kIsometric);
  EXPECT_EQ(paper.deformation.stiffness, std::nullopt);
  EXPECT_EQ(rubber.deformation.kind, DeformationKind::kExtensible);
  EXPECT_EQ(rubber.deformation.stiffness, 30.0);
  // A row whose parameters do not fit its model is named when read, not used.
  db.connection_for_tests().Exec("UPDATE objects SET deformation_params = '{}' WHERE name = 'rubber'");
  testing::ExpectError([&] { db.FindObject("rubber"); }, "stiffness");
}

// A version-1 database (ids could be reused) is migrated by the built-in migrations when
// opened for writing, keeps its objects, and from then on never reuses an id.
TEST(ObjectDatabase, VersionOneDatabaseIsMigratedAndIdsAreNeverReused) {
  testing::TempDir dir;
  const auto path = dir / "o.db";
  int64_t b_id = 0;
  {
    ObjectDatabase db(path, ObjectDatabase::Mode::kCreate);
    db.PutObject(MakeEntry("a", 4, false));
    b_id = db.PutObject(MakeEntry("b", 4, false));
    MakeVersionTwo(db);
    db.connection_for_tests().Exec("DROP TABLE object_id_sequence; PRAGMA user_version = 1;");
  }
  EXPECT_THROW(ObjectDatabase(path, ObjectDatabase::Mode::kReadOnly), Error);
  ObjectDatabase db(path, ObjectDatabase::Mode::kReadWrite);
  EXPECT_EQ(db.SchemaVersion(), kObjectDbSchemaVersion);
  ASSERT_EQ(db.ListObjects().size(), 2u);
  // The newest object removed, then another added: SQLite alone would hand out b's id again.
  ASSERT_TRUE(db.RemoveObject("b"));
  const int64_t c_id = db.PutObject(MakeEntry("c", 4, false));
  EXPECT_GT(c_id, b_id);
  // Replacing the newest object gives it a new id too.
  const int64_t c2_id = db.PutObject(MakeEntry("c", 5, false));
  EXPECT_GT(c2_id, c_id);
  EXPECT_EQ(db.FindObject("c")->id, c2_id);
}

TEST(ObjectDatabase, CheckFindsCorruptBlobs) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  db.PutObject(MakeEntry("a", 4, false));
  db.connection_for_tests().Exec("UPDATE features SET descriptors = x'00'");
  const auto problems = db.Check();
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("features.descriptors"), std::string::npos) << problems[0];
}

}  // namespace
}  // namespace defrecon
