#include "recognition/recognition_index.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <tuple>

#include "util/error.h"
#include "util/files.h"
#include "util/option_check.h"
#include "util/progress.h"

namespace defrecon {
namespace {

std::string RunIndexVocab(const ObjectDatabase& db, const std::string& flags = "") {
  return "run 'index-vocab --db " + db.path().string() + flags + "'";
}

// The tree's parameters as index-vocab stores them (vocab_tree.params): a JSON object, with a
// string tree_id and a count training_descriptors when they are there. Fails naming the field.
Json TreeParams(const ObjectDatabase& db, const std::string& text) {
  Json params;  // ParseJson: nesting limited, so a hostile row cannot exhaust the stack
  try {
    params = ParseJson(text, db.path().string() + ": vocab_tree.params");
  } catch (const Error&) {
    params = Json();  // named below with the command that rewrites it
  }
  if (!params.is_object() || (params.contains("tree_id") && !params["tree_id"].is_string()) ||
      (params.contains("training_descriptors") &&
       !params["training_descriptors"].is_number_unsigned()))
    Fail(db.path().string(), "vocab_tree.params",
         "expected a JSON object {tree_id: string, training_descriptors: count, ...}; " +
             RunIndexVocab(db, " --rebuild"));
  return params;
}

// A seeded sample of at most `max` of the `total` descriptors, as sorted global indices.
std::vector<size_t> SampleIndices(size_t total, size_t max, uint64_t seed) {
  std::vector<size_t> all(total);
  std::iota(all.begin(), all.end(), size_t{0});
  if (total <= max) return all;
  std::mt19937_64 rng(seed);
  for (size_t i = 0; i < max; ++i) {  // partial Fisher-Yates
    const size_t j = i + rng() % (total - i);
    std::swap(all[i], all[j]);
  }
  all.resize(max);
  std::sort(all.begin(), all.end());
  return all;
}

Descriptors TrainingSample(const ObjectDatabase& db,
                           const std::vector<std::pair<int64_t, size_t>>& counts,
                           const std::vector<size_t>& sample) {
  Descriptors training(static_cast<Eigen::Index>(sample.size()), kDescriptorDim);
  size_t offset = 0, next = 0;
  for (const auto& [id, count] : counts) {
    if (next < sample.size() && sample[next] < offset + count) {
      const Descriptors d = db.LoadDescriptors(id);
      while (next < sample.size() && sample[next] < offset + count) {
        training.row(static_cast<Eigen::Index>(next)) =
            d.row(static_cast<Eigen::Index>(sample[next] - offset));
        ++next;
      }
    }
    offset += count;
  }
  return training;
}

// Each object's descriptors to their leaves, objects in parallel (deterministic).
std::vector<std::vector<int>> QuantizeAll(const VocabTree& tree,
                                          const std::vector<Descriptors>& descriptors) {
  std::vector<std::vector<int>> leaves(descriptors.size());
  tbb::parallel_for(size_t{0}, descriptors.size(),
                    [&](size_t o) { leaves[o] = tree.Quantize(descriptors[o]); });
  return leaves;
}

}  // namespace

std::filesystem::path DefaultIndexPath(const std::filesystem::path& database) {
  std::filesystem::path p = database;
  p += ".rindex";
  return p;
}

std::filesystem::path IndexPath(const std::filesystem::path& database,
                                const std::filesystem::path& index_file) {
  return index_file.empty() ? DefaultIndexPath(database) : index_file;
}

std::string IndexStamp(const ObjectDatabase& db) {
  const std::optional<StoredVocabTree> tree = db.LoadVocabTreeParams();
  if (!tree || tree->format_version != kVocabFormatVersion) return "";
  const std::string tree_id = TreeParams(db, tree->params).value("tree_id", std::string());
  // FNV-1a over the ids of the objects with current words, in id order.
  uint64_t hash = 0xcbf29ce484222325ULL;
  size_t count = 0;
  for (const auto& [object_id, name] : db.IndexedObjects(kVocabFormatVersion)) {
    uint64_t id = static_cast<uint64_t>(object_id);
    for (int b = 0; b < 8; ++b, id >>= 8) hash = (hash ^ (id & 0xff)) * 0x100000001b3ULL;
    ++count;
  }
  char text[64];
  std::snprintf(text, sizeof(text), ":%zu:%016llx", count, static_cast<unsigned long long>(hash));
  return tree_id + text;
}

namespace {

// One snapshot of the index tables: everything but the word matcher, and what the matcher is
// made of (the objects kept from `previous`, the others' descriptors and leaves).
struct Snapshot {
  RecognitionIndex index;                      // without matcher
  const RecognitionIndex* previous = nullptr;  // null when of no use
  std::vector<bool> kept;                      // per object of `previous`
  std::vector<Descriptors> descriptors;        // of the objects not kept
  std::vector<std::vector<int>> leaves;
  size_t reused = 0;

  WordMatcher::Layout Layout() const {
    return WordMatcher::MergedLayout(previous->matcher, kept, descriptors, leaves);
  }
  WordMatcher Matcher() const {
    return previous ? WordMatcher(Layout())
                    : WordMatcher(index.tree.num_nodes(), descriptors, leaves);
  }
};

Snapshot ReadSnapshot(const ObjectDatabase& db, const RecognitionIndex* previous) {
  const std::string where = db.path().string();
  Snapshot snap;
  RecognitionIndex& r = snap.index;
  std::vector<IndexedObject> added;
  db.ReadTransaction([&] {
    const std::optional<StoredVocabTree> stored = db.LoadVocabTree();
    if (!stored || stored->format_version != kVocabFormatVersion)
      Fail(where, "vocab_tree", "no current recognition index; " + RunIndexVocab(db));
    r.tree = VocabTree::Deserialize(stored->data, where);
    r.params = TreeParams(db, stored->params);
    r.stamp = IndexStamp(db);
    const std::string tree_id = r.params.value("tree_id", std::string());
    if (previous &&
        (tree_id.empty() || previous->params.value("tree_id", std::string()) != tree_id))
      previous = nullptr;
    std::map<int64_t, size_t> previous_index;
    if (previous) {
      snap.kept.assign(previous->objects.size(), false);
      for (size_t o = 0; o < previous->objects.size(); ++o)
        previous_index[previous->objects[o].id] = o;
    }
    for (const auto& [id, name] : db.IndexedObjects(kVocabFormatVersion)) {
      const IndexedObject o{id, name};
      r.objects.push_back(o);
      const auto p = previous_index.find(o.id);
      if (p != previous_index.end() && previous->objects[p->second].name == o.name) {
        snap.kept[p->second] = true;
        continue;
      }
      added.push_back(o);
      snap.descriptors.push_back(db.LoadDescriptors(o.id));
      const std::vector<unsigned char> blob = db.LoadObjectWords(o.id);
      snap.leaves.push_back(DeserializeLeaves(blob.data(), blob.size(), r.tree,
                                              static_cast<size_t>(snap.descriptors.back().rows()),
                                              where + ": object " + o.name));
    }
    r.unindexed = db.CountObjectsWithoutWords(kVocabFormatVersion);
  });
  if (r.objects.empty())
    Fail(where, "object_words", "no object is indexed; " + RunIndexVocab(db, " --add"));
  // Ids are never reused, so an object of `previous` under the same id has the same
  // descriptors, and new objects have the highest ids: the kept objects come first, in their
  // order, then the added ones. Otherwise (an object restored by hand?) read everything.
  if (previous) {
    const size_t num_kept = r.objects.size() - added.size();
    for (size_t o = 0; o < added.size(); ++o)
      if (r.objects[num_kept + o].id != added[o].id) return ReadSnapshot(db, nullptr);
    snap.previous = previous;
    snap.reused = num_kept;
  }
  std::vector<WordCounts> words;
  if (previous) {
    std::vector<WordCounts> previous_words = previous->matcher.ObjectWords();
    for (size_t o = 0; o < snap.kept.size(); ++o)
      if (snap.kept[o]) words.push_back(std::move(previous_words[o]));
  }
  for (const std::vector<int>& l : snap.leaves) words.push_back(CountWords(l));
  r.index = InvertedIndex(r.tree, words);
  return snap;
}

}  // namespace

namespace {

// A new tree over a seeded sample of all descriptors, and its params (with a random identity).
std::pair<VocabTree, Json> TrainTree(const ObjectDatabase& db,
                                     const std::vector<std::pair<int64_t, size_t>>& counts,
                                     const IndexOptions& options, IndexReport& report) {
  if (report.total_descriptors == 0)
    Fail(db.path().string(), "",
         "no object descriptors to train a vocabulary tree on (ingest objects first)");
  const Stopwatch clock;
  VocabTreeParams tree_params = options.tree;
  size_t sample_size = options.max_training;
  if (tree_params.depth <= 0) {
    tree_params.depth = DefaultDepth(std::min(report.total_descriptors, options.max_training),
                                     report.total_descriptors, tree_params.branching);
    const double ten_per_leaf = 10 * std::pow(tree_params.branching, tree_params.depth);
    if (ten_per_leaf > static_cast<double>(sample_size))
      sample_size = static_cast<size_t>(ten_per_leaf);
  }
  const std::vector<size_t> sample =
      SampleIndices(report.total_descriptors, sample_size, options.tree.seed);
  VocabTree tree = VocabTree::Train(TrainingSample(db, counts, sample), tree_params);
  report.training_descriptors = sample.size();
  report.train_ms = clock.Ms();
  // The tree's identity for index files: random, so two databases never share one (the tree
  // itself is a function of the seed and the descriptors).
  std::random_device entropy;
  char tree_id[32];
  std::snprintf(tree_id, sizeof(tree_id), "%08x%08x", entropy(), entropy());
  Json params = {{"tree_id", tree_id},
                 {"branching", tree.branching()},
                 {"depth", tree.depth()},
                 {"seed", options.tree.seed},
                 {"iterations", options.tree.iterations},
                 {"training_descriptors", sample.size()},
                 {"total_descriptors", report.total_descriptors},
                 {"num_objects", counts.size()},
                 {"num_nodes", tree.num_nodes()},
                 {"num_leaves", tree.NumLeaves()}};
  return {std::move(tree), std::move(params)};
}

// The objects' leaves as object_words rows. SQLite reads stay on this thread; quantizing runs
// in parallel, in batches.
std::vector<StoredObjectWords> Quantize(const ObjectDatabase& db, const VocabTree& tree,
                                        const std::vector<int64_t>& objects) {
  std::vector<StoredObjectWords> words(objects.size());
  Progress progress("index-vocab: quantizing", objects.size());
  const size_t batch = 64;
  for (size_t start = 0; start < objects.size(); start += batch) {
    const size_t end = std::min(objects.size(), start + batch);
    std::vector<Descriptors> descriptors(end - start);
    for (size_t i = start; i < end; ++i) descriptors[i - start] = db.LoadDescriptors(objects[i]);
    tbb::parallel_for(start, end, [&](size_t i) {
      words[i] = {objects[i], SerializeLeaves(tree.Quantize(descriptors[i - start]))};
      progress.Step();
    });
  }
  progress.Done();
  return words;
}

// The index file follows the tables; a kill before its rename leaves the old file, which the
// stamp then shows to be stale. A previous file on the same tree is the start of the new one
// (ids are never reused, so its objects still have its descriptors): an --add reads only the
// new objects from the database.
void WriteIndexFileIfStale(const ObjectDatabase& db, IndexReport& report) {
  RemoveDeadTemporaries(report.index_file.parent_path());  // up to date, nothing else would
  const std::string file_stamp = ReadIndexFileStamp(report.index_file);
  if (file_stamp != IndexStamp(db)) {
    const Stopwatch clock;
    std::optional<RecognitionIndex> previous;
    if (!report.trained && !file_stamp.empty()) {
      try {
        previous = ReadIndexFile(report.index_file);
      } catch (const Error&) {  // damaged: built from the tables alone
      }
    }
    const Snapshot snap = ReadSnapshot(db, previous ? &*previous : nullptr);
    if (snap.previous) {
      WriteIndexFile(report.index_file, snap.index, snap.Layout());
    } else {
      RecognitionIndex index = snap.index;
      index.matcher = snap.Matcher();
      WriteIndexFile(report.index_file, index);
    }
    report.file_reused_objects = snap.reused;
    report.file_written = true;
    report.file_ms = clock.Ms();
  }
  std::error_code ec;
  report.file_bytes = static_cast<size_t>(std::filesystem::file_size(report.index_file, ec));
}

}  // namespace

IndexReport UpdateRecognitionIndex(ObjectDatabase& db, const IndexOptions& options) {
  options.Check();
  IndexReport report;
  report.index_file = IndexPath(db.path(), options.index_file);
  const auto counts = db.DescriptorCounts();
  report.objects_total = counts.size();
  for (const auto& [id, n] : counts) report.total_descriptors += n;

  const std::optional<StoredVocabTree> stored = db.LoadVocabTree();
  report.trained = options.rebuild || !stored || stored->format_version != kVocabFormatVersion;
  VocabTree tree;
  Json params;
  std::vector<int64_t> todo;  // objects to quantize: all after training, else the new ones
  if (report.trained) {
    std::tie(tree, params) = TrainTree(db, counts, options, report);
    for (const auto& [id, n] : counts) todo.push_back(id);
  } else {
    tree = VocabTree::Deserialize(stored->data, db.path().string());
    params = TreeParams(db, stored->params);
    report.training_descriptors = params.value("training_descriptors", size_t{0});
    todo = db.ObjectsWithoutWords(kVocabFormatVersion);
  }
  report.num_nodes = tree.num_nodes();
  report.num_leaves = tree.NumLeaves();
  report.depth = tree.depth();
  const size_t stale = report.trained ? 0 : db.CountStaleWords(kVocabFormatVersion);

  const Stopwatch clock;
  const std::vector<StoredObjectWords> words = Quantize(db, tree, todo);
  report.quantize_ms = clock.Ms();
  report.objects_indexed = todo.size();

  // Nothing changed: no write at all (the database's modification time is what pipelines
  // compare photos' results with).
  if (report.trained || !todo.empty() || stale) {
    StoredVocabTree new_tree{kVocabFormatVersion, params.dump(), {}};
    if (report.trained) new_tree.data = tree.Serialize();
    db.PutRecognitionIndex(report.trained ? &new_tree : nullptr, kVocabFormatVersion, words);
    report.stale_removed = stale;
  }
  WriteIndexFileIfStale(db, report);
  return report;
}

RecognitionIndex BuildRecognitionIndex(const ObjectDatabase& db, const RecognitionIndex* previous,
                                       size_t* reused) {
  Snapshot snap = ReadSnapshot(db, previous);
  if (reused) *reused = snap.reused;
  snap.index.matcher = snap.Matcher();
  return std::move(snap.index);
}

RecognitionIndex LoadRecognitionIndex(const ObjectDatabase& db,
                                      const std::filesystem::path& index_file) {
  const std::string where = db.path().string();
  const std::filesystem::path file = IndexPath(db.path(), index_file);
  std::string stamp;
  size_t unindexed = 0;
  db.ReadTransaction([&] {
    stamp = IndexStamp(db);
    unindexed = db.CountObjectsWithoutWords(kVocabFormatVersion);
  });
  if (stamp.empty()) {
    const std::optional<StoredVocabTree> stored = db.LoadVocabTreeParams();
    if (!stored) Fail(where, "vocab_tree", "no recognition index; " + RunIndexVocab(db));
    Fail(where, "vocab_tree",
         "recognition index of format version " + std::to_string(stored->format_version) +
             ", this defrecon reads version " + std::to_string(kVocabFormatVersion) + "; " +
             RunIndexVocab(db, " --rebuild"));
  }
  if (!std::filesystem::exists(file))
    Fail(file.string(), "", "no recognition index file; " + RunIndexVocab(db) + " to write it");
  RecognitionIndex r = ReadIndexFile(file);
  if (r.stamp != stamp)
    Fail(file.string(), "stamp",
         "built from another state of " + where + " (index '" + r.stamp + "', database '" + stamp +
             "'): objects changed since (an ingest is running, or one stopped before its "
             "index-vocab step); wait for the ingest to finish, or " +
             RunIndexVocab(db) + " to bring it up to date");
  if (r.objects.empty())
    Fail(where, "object_words", "no object is indexed; " + RunIndexVocab(db, " --add"));
  r.unindexed = unindexed;
  return r;
}

RecognitionIndex BuildRecognitionIndex(const VocabTree& tree, std::vector<IndexedObject> objects,
                                       const std::vector<Descriptors>& descriptors,
                                       int first_level) {
  if (objects.size() != descriptors.size())
    Fail("BuildRecognitionIndex", "descriptors", "expected one descriptor set per object");
  RecognitionIndex r;
  r.tree = tree;
  r.objects = std::move(objects);
  const std::vector<std::vector<int>> leaves = QuantizeAll(tree, descriptors);
  std::vector<WordCounts> words;
  for (const auto& l : leaves) words.push_back(CountWords(l));
  r.index = InvertedIndex(tree, words, first_level);
  r.matcher = WordMatcher(tree.num_nodes(), descriptors, leaves);
  return r;
}

std::vector<Hypothesis> RankObjects(const RecognitionIndex& index,
                                    const std::vector<double>& scores,
                                    const std::vector<uint32_t>& word_matches,
                                    const RankOptions& options) {
  options.Check();
  const auto matches = [&](size_t i) { return word_matches.empty() ? 0u : word_matches[i]; };
  std::vector<size_t> order(scores.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return matches(a) != matches(b) ? matches(a) > matches(b) : scores[a] > scores[b];
  });
  const double best_score = scores.empty() ? 0.0 : *std::max_element(scores.begin(), scores.end());
  std::vector<Hypothesis> out;
  for (size_t i : order) {
    if (static_cast<int>(out.size()) >= options.max_hypotheses) break;
    if (matches(i) == 0 && (scores[i] <= 0 || scores[i] < options.min_relative_score * best_score))
      continue;
    Hypothesis h;
    h.rank = static_cast<int>(out.size()) + 1;
    h.name = index.objects[i].name;
    h.object_id = index.objects[i].id;
    h.score = scores[i];
    h.word_matches = static_cast<int>(matches(i));
    out.push_back(std::move(h));
  }
  return out;
}

std::vector<Hypothesis> RankObjects(const RecognitionIndex& index,
                                    const std::vector<double>& scores, const RankOptions& options) {
  return RankObjects(index, scores, {}, options);
}

std::vector<Hypothesis> RecognizeDescriptors(const RecognitionIndex& index,
                                             const Descriptors& descriptors,
                                             const RankOptions& options,
                                             std::map<std::string, double>* timings_ms) {
  options.Check();
  const auto timed = [&](const char* stage, auto&& step) {
    const Stopwatch clock;
    auto result = step();
    if (timings_ms) (*timings_ms)[stage] = clock.Ms();
    return result;
  };
  const auto leaves = timed("quantize", [&] { return index.tree.Quantize(descriptors); });
  const auto scores = timed("score", [&] { return index.index.Score(CountWords(leaves)); });
  std::vector<WordMatcher::Match> pairs;
  const auto matches = timed("word_matches", [&] {
    return index.matcher.Votes(descriptors, leaves, options.word_match_ratio, &pairs);
  });
  std::vector<Hypothesis> hypotheses = RankObjects(index, scores, matches, options);
  // Each hypothesis's word matches, by photo feature.
  std::map<int64_t, Hypothesis*> by_id;
  for (Hypothesis& h : hypotheses) by_id[h.object_id] = &h;
  std::map<int32_t, Hypothesis*> by_object;  // by index position, as the matches name them
  for (size_t o = 0; o < index.objects.size() && by_object.size() < by_id.size(); ++o)
    if (const auto h = by_id.find(index.objects[o].id); h != by_id.end())
      by_object[static_cast<int32_t>(o)] = h->second;
  std::sort(
      pairs.begin(), pairs.end(),
      [](const WordMatcher::Match& a, const WordMatcher::Match& b) { return a.query < b.query; });
  for (const WordMatcher::Match& m : pairs)
    if (const auto h = by_object.find(m.object); h != by_object.end())
      h->second->word_match_pairs.emplace_back(static_cast<int>(m.query), static_cast<int>(m.row));
  return hypotheses;
}

void IndexOptions::Check() const {
  tree.Check();
  CheckAtLeast("IndexOptions", "max_training", static_cast<double>(max_training), 1);
}

void RankOptions::Check() const {
  CheckAtLeast("RankOptions", "max_hypotheses", max_hypotheses, 1);
  CheckInRange("RankOptions", "min_relative_score", min_relative_score, 0, 1);
  CheckOption(word_match_ratio > 0 && word_match_ratio <= 1, "RankOptions", "word_match_ratio",
              "a number in (0, 1]", word_match_ratio);
}

}  // namespace defrecon
