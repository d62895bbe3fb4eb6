#include "recognition/recognition_index.h"

#include <gtest/gtest.h>

#include <random>

#include "objectdb/sqlite.h"
#include "testing.h"
#include "util/error.h"
#include "util/files.h"

namespace defrecon {
namespace {

// Each object has its own cluster centres (its "texture") plus shared clutter.
Descriptors ObjectDescriptors(uint64_t object_seed, int count) {
  std::mt19937_64 rng(object_seed);
  std::vector<std::vector<int>> centres(8, std::vector<int>(kDescriptorDim));
  for (auto& c : centres)
    for (int& v : c) v = static_cast<int>(rng() % 256);
  std::normal_distribution<double> jitter(0, 12);
  Descriptors d(count, kDescriptorDim);
  for (int i = 0; i < count; ++i) {
    const auto& c = centres[i % centres.size()];
    for (int k = 0; k < kDescriptorDim; ++k)
      d(i, k) = static_cast<uint8_t>(std::clamp<long>(std::lround(c[k] + jitter(rng)), 0, 255));
  }
  return d;
}

ObjectEntry MakeEntry(const std::string& name, const Descriptors& descriptors) {
  ObjectEntry e;
  e.record.name = name;
  e.record.kind = ObjectKind::kDevelopable;
  e.record.width_mm = 100;
  e.record.height_mm = 100;
  e.record.manifest = "{}";
  e.mesh = MakeGridMesh(100, 100, 50);
  const size_t n = descriptors.rows();
  e.features.keypoints.resize(n);
  e.features.descriptors = descriptors;
  e.features.points.assign(n, Eigen::Vector3f::Zero());
  e.features.locations.assign(n, SurfacePoint{0, Eigen::Vector3f(1, 0, 0)});
  return e;
}

// Objects "obj<first>"... "obj<first + n - 1>", each of `count` descriptors from its own seed.
void PutObjects(ObjectDatabase& db, int n, uint64_t first_seed, int count) {
  for (int i = 0; i < n; ++i)
    db.PutObject(MakeEntry("obj" + std::to_string(i), ObjectDescriptors(first_seed + i, count)));
}

std::vector<std::string> Ranking(const RecognitionIndex& index, const Descriptors& query) {
  RankOptions all;
  all.max_hypotheses = 1000;
  all.min_relative_score = 0;
  std::vector<std::string> names;
  for (const Hypothesis& h :
       RankObjects(index, index.index.Score(CountWords(index.tree.Quantize(query))), all))
    names.push_back(h.name + ":" + std::to_string(h.score));
  return names;
}

IndexOptions SmallTree() {
  IndexOptions o;
  o.tree.branching = 4;
  o.tree.depth = 3;
  return o;
}

TEST(RecognitionIndex, NoIndexTellsToRunIndexVocab) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  db.PutObject(MakeEntry("a", ObjectDescriptors(1, 50)));
  testing::ExpectError([&] { LoadRecognitionIndex(db); }, "index-vocab");
  UpdateRecognitionIndex(db, SmallTree());
  EXPECT_EQ(LoadRecognitionIndex(db).objects.size(), 1u);
  db.connection_for_tests().Exec("UPDATE vocab_tree SET format_version = 0");
  db.connection_for_tests().Exec("UPDATE object_words SET format_version = 0");
  try {
    LoadRecognitionIndex(db);
    FAIL() << "loaded an index of an older format";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("index-vocab"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("version 0"), std::string::npos) << e.what();
  }
  // --add on an old-format index retrains.
  EXPECT_TRUE(UpdateRecognitionIndex(db, SmallTree()).trained);
  EXPECT_EQ(LoadRecognitionIndex(db).objects.size(), 1u);
}

TEST(RecognitionIndex, AddRanksAsARebuildOnTheSameTree) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  PutObjects(db, 6, 100, 120);
  const IndexReport first = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_TRUE(first.trained);
  EXPECT_EQ(first.objects_indexed, 6u);
  const std::vector<unsigned char> tree_blob = LoadRecognitionIndex(db).tree.Serialize();

  // Add two, replace one with other contents, remove one; then --add.
  db.PutObject(MakeEntry("obj6", ObjectDescriptors(106, 120)));
  db.PutObject(MakeEntry("obj7", ObjectDescriptors(107, 90)));
  db.PutObject(MakeEntry("obj2", ObjectDescriptors(555, 100)));
  ASSERT_TRUE(db.RemoveObject("obj4"));
  const IndexReport add = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_FALSE(add.trained);
  EXPECT_EQ(add.objects_indexed, 3u);  // obj6, obj7 and the new obj2
  const RecognitionIndex added = LoadRecognitionIndex(db);
  EXPECT_EQ(added.tree.Serialize(), tree_blob);
  EXPECT_EQ(added.objects.size(), 7u);
  EXPECT_EQ(added.unindexed, 0u);

  // The same tree with every current object quantized afresh: what a rebuild would hold.
  std::vector<WordCounts> words;
  RecognitionIndex fresh;
  fresh.tree = added.tree;
  for (const ObjectRecord& r : db.ListObjects()) {
    fresh.objects.push_back({r.id, r.name});
    words.push_back(CountWords(fresh.tree.Quantize(db.LoadFeatures(r.id).descriptors)));
  }
  fresh.index = InvertedIndex(fresh.tree, words);
  ASSERT_EQ(fresh.objects.size(), added.objects.size());

  for (uint64_t seed : {106, 107, 555, 102, 101, 104}) {
    const Descriptors query = ObjectDescriptors(seed, 60);
    const std::vector<std::string> a = Ranking(added, query), b = Ranking(fresh, query);
    EXPECT_EQ(a, b) << "query " << seed;
    ASSERT_FALSE(a.empty());
  }
  // The replaced object is found by its new contents, the removed one not at all.
  EXPECT_EQ(Ranking(added, ObjectDescriptors(555, 60))[0].substr(0, 5), "obj2:");
  for (const std::string& s : Ranking(added, ObjectDescriptors(104, 60)))
    EXPECT_NE(s.substr(0, 5), "obj4:");

  // A rebuild trains a new tree; the ranking of an object's own view stays first.
  IndexOptions rebuild = SmallTree();
  rebuild.rebuild = true;
  EXPECT_TRUE(UpdateRecognitionIndex(db, rebuild).trained);
  EXPECT_EQ(Ranking(LoadRecognitionIndex(db), ObjectDescriptors(107, 60))[0].substr(0, 5), "obj7:");
}

TEST(RecognitionIndex, TrainingSampleIsCappedAndDeterministic) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  for (int i = 0; i < 4; ++i)
    db.PutObject(MakeEntry("o" + std::to_string(i), ObjectDescriptors(10 + i, 200)));
  IndexOptions o = SmallTree();
  o.max_training = 300;
  const IndexReport r = UpdateRecognitionIndex(db, o);
  EXPECT_EQ(r.training_descriptors, 300u);
  EXPECT_EQ(r.total_descriptors, 800u);
  const std::vector<unsigned char> blob = LoadRecognitionIndex(db).tree.Serialize();
  o.rebuild = true;
  UpdateRecognitionIndex(db, o);
  EXPECT_EQ(LoadRecognitionIndex(db).tree.Serialize(), blob);
}

// The message of the Error `body` throws ("" when it does not throw).
template <typename F>
std::string ErrorOf(F&& body) {
  try {
    body();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RecognitionIndexFile, MappedFileQueriesAsTheIndexBuiltInMemory) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  PutObjects(db, 5, 200, 150);
  const IndexReport r = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_TRUE(r.file_written);
  EXPECT_EQ(r.index_file, DefaultIndexPath(db.path()));
  EXPECT_GT(r.file_bytes, 5u * 150 * kDescriptorDim);
  const RecognitionIndex mapped = LoadRecognitionIndex(db);
  const RecognitionIndex memory = BuildRecognitionIndex(db);
  ASSERT_EQ(mapped.objects.size(), 5u);
  EXPECT_EQ(mapped.stamp, IndexStamp(db));
  EXPECT_EQ(mapped.tree.Serialize(), memory.tree.Serialize());
  RankOptions options;
  options.max_hypotheses = 10;
  for (uint64_t seed : {200, 203, 204, 999}) {
    const Descriptors query = ObjectDescriptors(seed, 80);
    const std::vector<Hypothesis> a = RecognizeDescriptors(mapped, query, options);
    const std::vector<Hypothesis> b = RecognizeDescriptors(memory, query, options);
    ASSERT_EQ(a.size(), b.size()) << seed;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].name, b[i].name);
      EXPECT_EQ(a[i].word_matches, b[i].word_matches);
      EXPECT_DOUBLE_EQ(a[i].score, b[i].score);
    }
    if (seed != 999) {
      ASSERT_FALSE(a.empty());
      EXPECT_EQ(a[0].name, "obj" + std::to_string(seed - 200));
    }
  }
}

TEST(RecognitionIndexFile, StaleMissingOrForeignFilesAreRefusedAndRebuiltWithoutQuantizing) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  PutObjects(db, 4, 300, 100);
  UpdateRecognitionIndex(db, SmallTree());
  const fs::path file = DefaultIndexPath(db.path());

  // Nothing changed: neither the database nor the file is written again.
  const std::string db_bytes = testing::FileBytes(db.path());
  const auto file_time = fs::last_write_time(file);
  const IndexReport again = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_FALSE(again.file_written);
  EXPECT_EQ(again.objects_indexed, 0u);
  EXPECT_EQ(testing::FileBytes(db.path()), db_bytes);
  EXPECT_EQ(fs::last_write_time(file), file_time);

  // A new object leaves the file current (recognize warns that it is not indexed yet).
  db.PutObject(MakeEntry("obj4", ObjectDescriptors(304, 100)));
  EXPECT_EQ(LoadRecognitionIndex(db).unindexed, 1u);
  UpdateRecognitionIndex(db, SmallTree());
  EXPECT_EQ(LoadRecognitionIndex(db).objects.size(), 5u);

  // Replacing or removing one makes the file stale: refused with the command that fixes it.
  const fs::path kept = dir / "before.rindex";
  fs::copy_file(file, kept);
  db.PutObject(MakeEntry("obj1", ObjectDescriptors(311, 100)));
  UpdateRecognitionIndex(db, SmallTree());
  std::string error = ErrorOf([&] { LoadRecognitionIndex(db, kept); });
  EXPECT_NE(error.find("another state"), std::string::npos) << error;
  EXPECT_NE(error.find("index-vocab --db " + db.path().string()), std::string::npos) << error;
  ASSERT_TRUE(db.RemoveObject("obj2"));
  error = ErrorOf([&] { LoadRecognitionIndex(db); });
  EXPECT_NE(error.find("another state"), std::string::npos) << error;

  // A lost file is rebuilt from the tables alone: no object is quantized again.
  fs::remove(file);
  error = ErrorOf([&] { LoadRecognitionIndex(db); });
  EXPECT_NE(error.find("no recognition index file"), std::string::npos) << error;
  const IndexReport rewrite = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_TRUE(rewrite.file_written);
  EXPECT_EQ(rewrite.objects_indexed, 0u);
  EXPECT_EQ(LoadRecognitionIndex(db).objects.size(), 4u);

  // Another database's index, even one built from the same objects, is foreign.
  ObjectDatabase other(dir / "other.db", ObjectDatabase::Mode::kCreate);
  PutObjects(other, 4, 300, 100);
  UpdateRecognitionIndex(other, SmallTree());
  error = ErrorOf([&] { LoadRecognitionIndex(db, DefaultIndexPath(other.path())); });
  EXPECT_NE(error.find("another state"), std::string::npos) << error;
}

// index-vocab --add starts from the current file and reads only the new objects from the
// database; the file it writes is byte for byte the one built from the tables alone.
TEST(RecognitionIndexFile, AddStartsFromTheCurrentFileAndWritesWhatARebuildOfItWould) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  PutObjects(db, 5, 500, 120);
  UpdateRecognitionIndex(db, SmallTree());
  const fs::path file = DefaultIndexPath(db.path());
  const fs::path scratch = dir / "scratch.rindex";
  const auto from_tables = [&] {
    WriteIndexFile(scratch, BuildRecognitionIndex(db));
    return testing::FileBytes(scratch);
  };

  // Two added, one replaced, one removed (the newest: its id is not handed out again).
  db.PutObject(MakeEntry("obj5", ObjectDescriptors(505, 100)));
  db.PutObject(MakeEntry("obj6", ObjectDescriptors(506, 140)));
  UpdateRecognitionIndex(db, SmallTree());
  ASSERT_TRUE(db.RemoveObject("obj6"));
  db.PutObject(MakeEntry("obj7", ObjectDescriptors(507, 90)));
  db.PutObject(MakeEntry("obj1", ObjectDescriptors(511, 110)));
  ASSERT_TRUE(db.RemoveObject("obj3"));
  const std::string before_add = testing::FileBytes(file);
  const IndexReport add = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_TRUE(add.file_written);
  EXPECT_EQ(add.objects_indexed, 2u);      // obj7 and the new obj1
  EXPECT_EQ(add.file_reused_objects, 4u);  // obj0, obj2, obj4, obj5
  EXPECT_EQ(testing::FileBytes(file), from_tables());
  const RecognitionIndex index = LoadRecognitionIndex(db);
  EXPECT_EQ(RecognizeDescriptors(index, ObjectDescriptors(507, 60), RankOptions())[0].name, "obj7");
  EXPECT_EQ(RecognizeDescriptors(index, ObjectDescriptors(511, 60), RankOptions())[0].name, "obj1");

  // Any earlier file on the same tree is a start (here the one before obj7 and the new obj1);
  // a file on another tree is not.
  db.PutObject(MakeEntry("obj8", ObjectDescriptors(508, 100)));
  UpdateRecognitionIndex(db, SmallTree());
  WriteFileAtomic(file, before_add);
  db.PutObject(MakeEntry("obj9", ObjectDescriptors(509, 100)));
  const IndexReport earlier = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_EQ(earlier.file_reused_objects, 4u);  // obj0, obj2, obj4, obj5 again
  EXPECT_EQ(testing::FileBytes(file), from_tables());
  ObjectDatabase other(dir / "other.db", ObjectDatabase::Mode::kCreate);
  PutObjects(other, 5, 500, 120);
  UpdateRecognitionIndex(other, SmallTree());
  fs::copy_file(DefaultIndexPath(other.path()), file, fs::copy_options::overwrite_existing);
  const IndexReport foreign = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_TRUE(foreign.file_written);
  EXPECT_EQ(foreign.file_reused_objects, 0u);
  EXPECT_EQ(testing::FileBytes(file), from_tables());
}

TEST(RecognitionIndexFile, DamagedFilesFailNamingTheFile) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  PutObjects(db, 3, 400, 100);
  UpdateRecognitionIndex(db, SmallTree());
  const fs::path file = DefaultIndexPath(db.path());
  const std::string bytes = testing::FileBytes(file);
  const fs::path damaged = dir / "damaged.rindex";
  const auto expect_refused = [&](const std::string& contents, const std::string& what) {
    WriteFileAtomic(damaged, contents);
    const std::string e = ErrorOf([&] { ReadIndexFile(damaged); });
    EXPECT_NE(e.find(damaged.string()), std::string::npos) << what << ": " << e;
  };
  expect_refused("", "empty");
  expect_refused(bytes.substr(0, 5000), "truncated");
  expect_refused(bytes.substr(0, bytes.size() - 100), "cut short");
  std::string version = bytes;
  version[8] = 9;
  expect_refused(version, "another file version");
  std::string magic = bytes;
  magic[0] = 'X';
  expect_refused(magic, "not an index file");
  // A name that would become a path downstream.
  const IndexReport r = UpdateRecognitionIndex(db, SmallTree());
  EXPECT_FALSE(r.file_written);
  RecognitionIndex index = ReadIndexFile(file);
  index.objects[1].name = "../x";
  WriteIndexFile(damaged, index);
  const std::string e = ErrorOf([&] { ReadIndexFile(damaged); });
  EXPECT_NE(e.find("[a-z0-9_-]+"), std::string::npos) << e;
  // Corrupt numbers inside the lists never read out of bounds (the matcher's and inverted
  // files' object numbers are checked where they are used).
  std::string corrupt = bytes;
  for (size_t i = bytes.size() / 2; i < bytes.size(); i += 7) corrupt[i] = static_cast<char>(0xff);
  WriteFileAtomic(damaged, corrupt);
  try {
    const RecognitionIndex c = ReadIndexFile(damaged);
    RecognizeDescriptors(c, ObjectDescriptors(400, 50), RankOptions());
  } catch (const Error&) {
  }
}

// fuzz_objectdb: vocab_tree.params that are not a JSON object, or whose tree_id is not a
// string, escaped from IndexStamp as nlohmann's type_error (index-vocab --add and index files
// with such params the same). Refused naming the database or the file and the field.
TEST(RecognitionIndex, MalformedTreeParamsAreRefusedNamingTheField) {
  testing::TempDir dir;
  ObjectDatabase db(dir / "o.db", ObjectDatabase::Mode::kCreate);
  PutObjects(db, 2, 500, 60);
  UpdateRecognitionIndex(db, SmallTree());
  RecognitionIndex index = ReadIndexFile(DefaultIndexPath(db.path()));
  index.params = Json::array({1, 2});
  WriteIndexFile(dir / "damaged.rindex", index);
  const std::string file_error = ErrorOf([&] { ReadIndexFile(dir / "damaged.rindex"); });
  EXPECT_NE(file_error.find("damaged.rindex: its params section"), std::string::npos) << file_error;
  for (const char* params :
       {"not json", "[1, 2]", "{\"tree_id\": 7}", "{\"training_descriptors\": \"many\"}"}) {
    db.connection_for_tests().Exec(std::string("UPDATE vocab_tree SET params = '") + params + "'");
    for (const std::string& e :
         {ErrorOf([&] { IndexStamp(db); }), ErrorOf([&] { BuildRecognitionIndex(db); }),
          ErrorOf([&] { UpdateRecognitionIndex(db, SmallTree()); })})
      EXPECT_NE(e.find(db.path().string() + ": vocab_tree.params"), std::string::npos)
          << params << ": " << e;
  }
  IndexOptions rebuild = SmallTree();  // what the message tells to run
  rebuild.rebuild = true;
  UpdateRecognitionIndex(db, rebuild);
  EXPECT_EQ(LoadRecognitionIndex(db).objects.size(), 2u);
}

}  // namespace
}  // namespace defrecon
