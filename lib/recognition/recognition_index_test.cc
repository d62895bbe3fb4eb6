#include "recognition/recognition_index.h"

#include <gtest/gtest.h>

#include <random>

#include "testing.h"
#include "util/error.h"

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
  try {
    LoadRecognitionIndex(db);
    FAIL() << "loaded a missing index";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("index-vocab"), std::string::npos) << e.what();
  }
  UpdateRecognitionIndex(db, SmallTree());
  EXPECT_EQ(LoadRecognitionIndex(db).objects.size(), 1u);
  db.connection().Exec("UPDATE vocab_tree SET format_version = 0");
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
  for (int i = 0; i < 6; ++i)
    db.PutObject(MakeEntry("obj" + std::to_string(i), ObjectDescriptors(100 + i, 120)));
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

}  // namespace
}  // namespace defrecon
