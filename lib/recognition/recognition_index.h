#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "objectdb/object_database.h"
#include "recognition/hypotheses_file.h"
#include "recognition/index_file.h"
#include "recognition/inverted_index.h"
#include "recognition/vocab_tree.h"
#include "recognition/word_matcher.h"
#include "util/json_io.h"

namespace defrecon {

struct IndexOptions {
  VocabTreeParams tree;
  // Training uses a seeded random sample of this many descriptors when there are more, or
  // of ten per leaf when the tree must be deeper (DefaultDepth(training, total, branching)).
  size_t max_training = 200000;
  bool rebuild = false;  // retrain even when a current tree exists
  // The recognition index file written after the tables; empty: DefaultIndexPath(database).
  std::filesystem::path index_file;
  // Fails (defrecon::Error) naming the first option out of its range, the tree's included.
  void Check() const;
};

struct IndexReport {
  bool trained = false;        // a new tree was trained (rebuild, or none / an old one)
  size_t objects_indexed = 0;  // objects whose words were (re)computed
  size_t objects_total = 0;
  size_t stale_removed = 0;  // word rows of objects no longer there
  size_t training_descriptors = 0, total_descriptors = 0;
  int num_nodes = 0, num_leaves = 0, depth = 0;
  double train_ms = 0, quantize_ms = 0;
  bool file_written = false;  // the index file was missing, stale or out of date
  // Objects the new file took from the previous one (the file was current before this
  // update and the tree is the same), not from the database.
  size_t file_reused_objects = 0;
  std::filesystem::path index_file;
  size_t file_bytes = 0;
  double file_ms = 0;  // reading the database (and the previous file) and writing the new one
};

// "<database>.rindex": where index-vocab writes and recognize reads the index by default.
std::filesystem::path DefaultIndexPath(const std::filesystem::path& database);
// `index_file`, or the default for `database` when it is empty (the --index options).
std::filesystem::path IndexPath(const std::filesystem::path& database,
                                const std::filesystem::path& index_file);

// What an index file must have been built from to be current: the tree's identity, chosen at
// random when it is trained, and the set of objects indexed on it ("<tree id>:<n>:<hash>").
// Any change of the index tables changes it; reading it costs two small queries.
std::string IndexStamp(const ObjectDatabase& db);

// index-vocab: brings the database's recognition index (tables vocab_tree, object_words)
// up to date in one transaction. Without a current tree, or with options.rebuild, it trains
// one over all objects' descriptors and quantizes every object; otherwise it quantizes only
// the objects that have no words yet (new or replaced ones: replacing an object gives it a new
// row, and its old words go with the old row) and drops words of removed objects. Then it
// writes the index file from the tables when that file is not current (IndexStamp), so a
// lost or stale file is rebuilt without quantizing anything again.
IndexReport UpdateRecognitionIndex(ObjectDatabase& db, const IndexOptions& options);

// The index of the tables as they are, built in memory from one snapshot of the database
// (what index-vocab writes to the index file). With `previous`, an index on the same tree
// (the mapped file before an --add), the objects it holds under the same id and name are
// taken from it and only the others are read from the database: the result is the same.
// `reused`, when given, receives the number of objects taken from `previous`.
RecognitionIndex BuildRecognitionIndex(const ObjectDatabase& db,
                                       const RecognitionIndex* previous = nullptr,
                                       size_t* reused = nullptr);

// Maps the index file (default: DefaultIndexPath) and checks it against the database: fails
// with the command that fixes it when the database has no index, or the file is missing, of
// another version, malformed, or built from another state of the database.
RecognitionIndex LoadRecognitionIndex(const ObjectDatabase& db,
                                      const std::filesystem::path& index_file = {});

// The same built in memory on `tree` from the objects' descriptors (benchmarks and
// experiments: the words are those index-vocab would store); first_level as InvertedIndex.
RecognitionIndex BuildRecognitionIndex(const VocabTree& tree, std::vector<IndexedObject> objects,
                                       const std::vector<Descriptors>& descriptors,
                                       int first_level = 1);

struct RankOptions {
  int max_hypotheses = 5;
  // Hypotheses scoring below this fraction of the best one are dropped (unless they have
  // word matches).
  double min_relative_score = 0.2;
  // Lowe's ratio for matches inside visual words (WordMatcher): they rank the hypotheses where
  // the tf-idf score alone confuses similar sheets (make eval, recognition figures).
  double word_match_ratio = 0.8;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// Objects by decreasing word matches, then tf-idf score (ties: lower object id), at most
// max_hypotheses. An object with no word match is kept only when its score is positive and
// at least min_relative_score of the best. `word_matches` empty: by score alone.
std::vector<Hypothesis> RankObjects(const RecognitionIndex& index,
                                    const std::vector<double>& scores,
                                    const std::vector<uint32_t>& word_matches,
                                    const RankOptions& options);
std::vector<Hypothesis> RankObjects(const RecognitionIndex& index,
                                    const std::vector<double>& scores, const RankOptions& options);

// The whole query of one photo's descriptors: quantize, tf-idf scores, word matches, rank.
// `timings_ms` (when given) receives the stages' times: quantize, score, word_matches.
std::vector<Hypothesis> RecognizeDescriptors(const RecognitionIndex& index,
                                             const Descriptors& descriptors,
                                             const RankOptions& options,
                                             std::map<std::string, double>* timings_ms = nullptr);

}  // namespace defrecon
