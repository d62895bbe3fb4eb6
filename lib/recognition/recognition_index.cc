#include "recognition/recognition_index.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "util/error.h"
#include "util/progress.h"

namespace defrecon {
namespace {

std::string RunIndexVocab(const ObjectDatabase& db, const std::string& flags = "") {
  return "run 'index-vocab --db " + db.path().string() + flags + "'";
}

struct StoredTree {
  int format_version = 0;
  std::string params;
  std::vector<unsigned char> data;
};

std::optional<StoredTree> ReadStoredTree(const SqliteConnection& c) {
  SqliteStatement s(c, "SELECT format_version, params, data FROM vocab_tree WHERE id = 1");
  if (!s.Step()) return std::nullopt;
  return StoredTree{static_cast<int>(s.Int(0)), s.Text(1), s.Blob(2)};
}

// (object id, descriptor count) of every object, by id.
std::vector<std::pair<int64_t, size_t>> DescriptorCounts(const SqliteConnection& c) {
  std::vector<std::pair<int64_t, size_t>> out;
  SqliteStatement s(c,
                    "SELECT o.id, coalesce(f.count, 0) FROM objects o LEFT JOIN features f ON "
                    "f.object_id = o.id ORDER BY o.id");
  while (s.Step()) out.emplace_back(s.Int(0), static_cast<size_t>(s.Int(1)));
  return out;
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
      const ObjectFeatures f = db.LoadFeatures(id);
      while (next < sample.size() && sample[next] < offset + count) {
        training.row(static_cast<Eigen::Index>(next)) =
            f.descriptors.row(static_cast<Eigen::Index>(sample[next] - offset));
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

IndexReport UpdateRecognitionIndex(ObjectDatabase& db, const IndexOptions& options) {
  const std::string where = db.path().string();
  SqliteConnection& c = db.connection();
  IndexReport report;
  const auto counts = DescriptorCounts(c);
  report.objects_total = counts.size();
  for (const auto& [id, n] : counts) report.total_descriptors += n;

  const std::optional<StoredTree> stored = ReadStoredTree(c);
  report.trained = options.rebuild || !stored || stored->format_version != kVocabFormatVersion;
  VocabTree tree;
  Json params;
  if (report.trained) {
    if (report.total_descriptors == 0)
      Fail(where, "", "no object descriptors to train a vocabulary tree on (ingest objects first)");
    Stopwatch clock;
    const std::vector<size_t> sample =
        SampleIndices(report.total_descriptors, options.max_training, options.tree.seed);
    const Descriptors training = TrainingSample(db, counts, sample);
    tree = VocabTree::Train(training, options.tree);
    report.training_descriptors = sample.size();
    report.train_ms = clock.Ms();
    params = {{"branching", tree.branching()},
              {"depth", tree.depth()},
              {"seed", options.tree.seed},
              {"iterations", options.tree.iterations},
              {"training_descriptors", sample.size()},
              {"total_descriptors", report.total_descriptors},
              {"num_objects", counts.size()},
              {"num_nodes", tree.num_nodes()},
              {"num_leaves", tree.NumLeaves()}};
  } else {
    tree = VocabTree::Deserialize(stored->data, where);
    params = Json::parse(stored->params, nullptr, false);
    report.training_descriptors = params.value("training_descriptors", size_t{0});
  }
  report.num_nodes = tree.num_nodes();
  report.num_leaves = tree.NumLeaves();
  report.depth = tree.depth();

  // Objects to quantize: all after training, else those without current words.
  std::vector<int64_t> todo;
  if (report.trained) {
    for (const auto& [id, n] : counts) todo.push_back(id);
  } else {
    SqliteStatement s(c,
                      "SELECT o.id FROM objects o LEFT JOIN object_words w ON w.object_id = o.id "
                      "AND w.format_version = ? WHERE w.object_id IS NULL ORDER BY o.id");
    s.Bind(1, static_cast<int64_t>(kVocabFormatVersion));
    while (s.Step()) todo.push_back(s.Int(0));
  }
  Stopwatch clock;
  std::vector<std::vector<unsigned char>> blobs(todo.size());
  Progress progress("index-vocab: quantizing", todo.size());
  // SQLite reads stay on this thread; quantizing runs in parallel, in batches.
  const size_t batch = 64;
  for (size_t start = 0; start < todo.size(); start += batch) {
    const size_t end = std::min(todo.size(), start + batch);
    std::vector<Descriptors> descriptors(end - start);
    for (size_t i = start; i < end; ++i)
      descriptors[i - start] = db.LoadFeatures(todo[i]).descriptors;
    tbb::parallel_for(start, end, [&](size_t i) {
      blobs[i] = SerializeWords(CountWords(tree.Quantize(descriptors[i - start])));
      progress.Step();
    });
  }
  progress.Done();
  report.quantize_ms = clock.Ms();
  report.objects_indexed = todo.size();

  db.WriteTransaction([&] {
    if (report.trained) {
      c.Exec("DELETE FROM object_words");
      c.Exec("DELETE FROM vocab_tree");
      const std::vector<unsigned char> data = tree.Serialize();
      SqliteStatement s(c,
                        "INSERT INTO vocab_tree (id, format_version, params, created_at, data) "
                        "VALUES (1, ?, ?, ?, ?)");
      s.Bind(1, static_cast<int64_t>(kVocabFormatVersion)).Bind(2, params.dump());
      s.Bind(3, UtcTimestamp()).BindBlob(4, data.data(), data.size()).Run();
    } else {
      SqliteStatement count(c,
                            "SELECT count(*) FROM object_words WHERE object_id NOT IN (SELECT id "
                            "FROM objects) OR format_version != ?");
      count.Bind(1, static_cast<int64_t>(kVocabFormatVersion));
      if (count.Step()) report.stale_removed = static_cast<size_t>(count.Int(0));
      SqliteStatement del(c,
                          "DELETE FROM object_words WHERE object_id NOT IN (SELECT id FROM "
                          "objects) OR format_version != ?");
      del.Bind(1, static_cast<int64_t>(kVocabFormatVersion)).Run();
    }
    SqliteStatement ins(c,
                        "INSERT OR REPLACE INTO object_words (object_id, format_version, data) "
                        "VALUES (?, ?, ?)");
    for (size_t i = 0; i < todo.size(); ++i) {
      ins.Reset();
      ins.Bind(1, todo[i]).Bind(2, static_cast<int64_t>(kVocabFormatVersion));
      ins.BindBlob(3, blobs[i].data(), blobs[i].size()).Run();
    }
  });
  return report;
}

RecognitionIndex LoadRecognitionIndex(const ObjectDatabase& db) {
  const std::string where = db.path().string();
  const SqliteConnection& c = db.connection();
  const std::optional<StoredTree> stored = ReadStoredTree(c);
  if (!stored) Fail(where, "vocab_tree", "no recognition index; " + RunIndexVocab(db));
  if (stored->format_version != kVocabFormatVersion)
    Fail(where, "vocab_tree",
         "recognition index of format version " + std::to_string(stored->format_version) +
             ", this defrecon reads version " + std::to_string(kVocabFormatVersion) + "; " +
             RunIndexVocab(db, " --rebuild"));
  RecognitionIndex r;
  r.tree = VocabTree::Deserialize(stored->data, where);
  r.params = Json::parse(stored->params, nullptr, false);
  std::vector<WordCounts> words;
  SqliteStatement s(c,
                    "SELECT o.id, o.name, w.format_version, w.data FROM objects o LEFT JOIN "
                    "object_words w ON w.object_id = o.id ORDER BY o.id");
  while (s.Step()) {
    if (s.IsNull(3) || s.Int(2) != kVocabFormatVersion) {
      ++r.unindexed;
      continue;
    }
    r.objects.push_back({s.Int(0), s.Text(1)});
    words.push_back(DeserializeWords(s.Blob(3), r.tree, where + ": object " + s.Text(1)));
  }
  if (r.objects.empty())
    Fail(where, "object_words", "no object is indexed; " + RunIndexVocab(db, " --add"));
  r.index = InvertedIndex(r.tree, words);
  // The word matcher needs each descriptor's leaf; the stored words keep only counts, so the
  // descriptors are quantized again.
  std::vector<Descriptors> descriptors(r.objects.size());
  for (size_t o = 0; o < r.objects.size(); ++o)
    descriptors[o] = db.LoadFeatures(r.objects[o].id).descriptors;
  r.matcher = WordMatcher(r.tree.num_nodes(), descriptors, QuantizeAll(r.tree, descriptors));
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
    out.push_back({static_cast<int>(out.size()) + 1, index.objects[i].name, index.objects[i].id,
                   scores[i], static_cast<int>(matches(i))});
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
  const auto timed = [&](const char* stage, auto&& step) {
    const Stopwatch clock;
    auto result = step();
    if (timings_ms) (*timings_ms)[stage] = clock.Ms();
    return result;
  };
  const auto leaves = timed("quantize", [&] { return index.tree.Quantize(descriptors); });
  const auto scores = timed("score", [&] { return index.index.Score(CountWords(leaves)); });
  const auto matches = timed("word_matches", [&] {
    return index.matcher.Votes(descriptors, leaves, options.word_match_ratio);
  });
  return RankObjects(index, scores, matches, options);
}

}  // namespace defrecon
