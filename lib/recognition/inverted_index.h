#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "recognition/vocab_tree.h"

namespace defrecon {

// Visual words of one image or object: (leaf node id, number of descriptors), by node id.
using WordCounts = std::vector<std::pair<int32_t, uint32_t>>;
WordCounts CountWords(const std::vector<int>& leaves);

// Blob of the object_words.data column, little-endian:
//   uint32 num_words | num_words x (int32 leaf node id, uint32 count), by increasing node id
std::vector<unsigned char> SerializeWords(const WordCounts& words);
// Fails naming `where` when malformed or when a node is not a leaf of `tree`.
WordCounts DeserializeWords(const std::vector<unsigned char>& blob, const VocabTree& tree,
                            const std::string& where);

// tf-idf vectors over all tree nodes and the inverted files scoring them (BRIEF §4). An
// object's count at a node, m_i, is the number of its descriptors whose leaf lies below it;
// w_i = ln(M / M_i) over the M objects, M_i of them with m_i > 0 (w_i = 0 where M_i = 0: no
// object to tell apart there); d_i = m_i w_i, L1-normalised; the query's q likewise.
class InvertedIndex {
 public:
  InvertedIndex() = default;
  // first_level > 1 leaves the nodes above that level out (weight 0), for experiments with
  // scoring on the finer levels only; 1 is BRIEF §4 (every node but the root).
  InvertedIndex(const VocabTree& tree, const std::vector<WordCounts>& objects, int first_level = 1);

  size_t num_objects() const { return num_objects_; }
  double weight(int node) const { return weights_[node]; }
  // Number of (node, object) entries of the inverted files, for size reports.
  size_t num_entries() const { return entries_.size(); }

  // Similarity 1 - ||q - d||_1 / 2 of every object (index order), through the inverted files
  // of the query's nodes only: ||q - d||_1 = 2 + sum over nodes with q_i, d_i != 0 of
  // (|q_i - d_i| - |q_i| - |d_i|). All zeros for a query with no weighted word.
  std::vector<double> Score(const WordCounts& query) const;

  // The L1-normalised tf-idf vector over all nodes, dense (tests, diagnostics).
  Eigen::VectorXd DenseVector(const WordCounts& words) const;

 private:
  struct Entry {
    int32_t object;
    float value;  // d_i
  };
  // Node counts m_i of `words`: (node, count) over the leaves' ancestors (root excluded).
  void AccumulateNodes(const WordCounts& words, std::vector<uint32_t>& counts,
                       std::vector<int32_t>& touched) const;

  std::vector<int32_t> parents_;
  std::vector<double> weights_;
  size_t num_objects_ = 0;
  std::vector<uint32_t> list_start_;  // node i's entries: [list_start_[i], list_start_[i+1])
  std::vector<Entry> entries_;
};

}  // namespace defrecon
