#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "recognition/vocab_tree.h"
#include "util/shared_array.h"

namespace defrecon {

// Visual words of one image or object: (leaf node id, number of descriptors), by node id.
using WordCounts = std::vector<std::pair<int32_t, uint32_t>>;
WordCounts CountWords(const std::vector<int>& leaves);

// Blob of the object_words.data column (format version 2), little-endian:
//   uint32 n | n x int32 leaf node id, one per descriptor of the object, in descriptor order
// The word counts follow from it (CountWords), and so do the word matcher's blocks: neither
// index-vocab --add nor the index file needs the objects quantized again.
std::vector<unsigned char> SerializeLeaves(const std::vector<int>& leaves);
// Fails naming `where` when malformed, when a node is not a leaf of `tree`, or when the count
// is not `expected_count` (the object's descriptors).
std::vector<int> DeserializeLeaves(const unsigned char* data, size_t size, const VocabTree& tree,
                                   size_t expected_count, const std::string& where);

// tf-idf vectors over all tree nodes and the inverted files scoring them. An
// object's count at a node, m_i, is the number of its descriptors whose leaf lies below it;
// w_i = ln(M / M_i) over the M objects, M_i of them with m_i > 0 (w_i = 0 where M_i = 0: no
// object to tell apart there); d_i = m_i w_i, L1-normalised; the query's q likewise.
class InvertedIndex {
 public:
  struct Entry {
    int32_t object;
    float value;  // d_i
  };
  // Everything the index holds, as the recognition index file stores it; the node parents
  // come from the tree.
  struct Arrays {
    SharedArray<double> weights;       // w_i per node
    SharedArray<uint32_t> list_start;  // node i's entries: [list_start[i], list_start[i+1])
    SharedArray<Entry> entries;
    uint64_t num_objects = 0;
  };

  InvertedIndex() = default;
  // first_level > 1 leaves the nodes above that level out (weight 0), for experiments with
  // scoring on the finer levels only; 1 is the paper's (every node but the root).
  InvertedIndex(const VocabTree& tree, const std::vector<WordCounts>& objects, int first_level = 1);
  // From stored arrays on `tree`; fails naming `where` when their sizes or lists do not fit
  // together. Entries naming an object out of range are ignored when scoring, so a corrupt
  // file can give wrong scores but never reads out of bounds.
  InvertedIndex(const VocabTree& tree, Arrays arrays, const std::string& where);

  const Arrays& arrays() const { return a_; }
  size_t num_objects() const { return a_.num_objects; }
  double weight(int node) const { return a_.weights[node]; }
  // Number of (node, object) entries of the inverted files, for size reports.
  size_t num_entries() const { return a_.entries.size(); }

  // Similarity 1 - ||q - d||_1 / 2 of every object (index order), through the inverted files
  // of the query's nodes only: ||q - d||_1 = 2 + sum over nodes with q_i, d_i != 0 of
  // (|q_i - d_i| - |q_i| - |d_i|). All zeros for a query with no weighted word.
  std::vector<double> Score(const WordCounts& query) const;

  // The L1-normalised tf-idf vector over all nodes, dense (tests, diagnostics).
  Eigen::VectorXd DenseVector(const WordCounts& words) const;

 private:
  // Node counts m_i of `words`: (node, count) over the leaves' ancestors (root excluded).
  void AccumulateNodes(const WordCounts& words, std::vector<uint32_t>& counts,
                       std::vector<int32_t>& touched) const;

  std::vector<int32_t> parents_;  // per node, from the tree (the root's -1)
  Arrays a_;
};

}  // namespace defrecon
