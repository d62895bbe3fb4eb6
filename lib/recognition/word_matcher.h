#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "features/features.h"
#include "util/mapped_file.h"
#include "util/shared_array.h"

namespace defrecon {

// Matches verified inside visual words, in the spirit of Hamming embedding (Jegou et al.,
// ECCV 2008): a tf-idf histogram says which words a photo shares with an object, not whether
// its descriptors are close. In a small database whose large objects reach nearly every word,
// their histograms look like any cluttered photo's (sample_data/eval: the 8000-feature
// poster ranked first in 9 of 10 photos). Here each photo descriptor is compared with the
// database descriptors of its own leaf, and counts for the object of the nearest one when it
// passes Lowe's ratio test against the second nearest there.
class WordMatcher {
 public:
  // Everything the matcher holds, as the recognition index file stores it: the database
  // descriptors grouped by leaf ("items"), with the object and descriptor row of each.
  struct Arrays {
    SharedArray<uint32_t> leaf_start;  // leaf i's items: [leaf_start[i], leaf_start[i + 1])
    SharedArray<int32_t> object;       // per item
    SharedArray<uint32_t> row;         // per item: its row in the object's features
    SharedArray<uint8_t> data;         // per item, kDescriptorDim bytes
    uint64_t num_objects = 0;
    // The file `object` and `data` are mapped from, if any: Votes releases the pages it has
    // gone past, so that a query's resident memory stays a window, not what it read.
    std::shared_ptr<const MappedFile> mapping;
  };

  WordMatcher() = default;
  // `leaves[o][r]`: the leaf of object o's descriptor r (the tree's Quantize).
  WordMatcher(int num_nodes, const std::vector<Descriptors>& descriptors,
              const std::vector<std::vector<int>>& leaves);
  // From stored arrays; fails naming `where` when their sizes do not fit together. Items
  // naming an object out of range never vote, so a corrupt file cannot read out of bounds.
  WordMatcher(Arrays arrays, const std::string& where);
  // The arrays of a matcher whose item descriptors are still where they are (runs of bytes
  // to concatenate), so that a file can be written from them without gathering them first.
  struct Layout {
    std::vector<uint32_t> leaf_start;
    std::vector<int32_t> object;
    std::vector<uint32_t> row;
    std::vector<std::pair<const uint8_t*, size_t>> data;  // pieces of the item descriptors
    uint64_t num_objects = 0;
  };
  // `previous`'s objects o with kept[o], in their order, followed by new objects as in the
  // first constructor: item for item the matcher of all their descriptors (index-vocab --add
  // on the mapped index file). The pieces point into `previous` and `descriptors`.
  static Layout MergedLayout(const WordMatcher& previous, const std::vector<bool>& kept,
                             const std::vector<Descriptors>& descriptors,
                             const std::vector<std::vector<int>>& leaves);
  explicit WordMatcher(Layout layout);

  // Each object's visual words, as CountWords of its descriptors' leaves.
  std::vector<std::vector<std::pair<int32_t, uint32_t>>> ObjectWords() const;

  const Arrays& arrays() const { return a_; }

  // Per object (index order): how many of the query descriptors match it. A leaf holding a
  // single database descriptor has no second nearest to test against: it never counts.
  // With `matches`, also every match counted: which query descriptor matched which object's
  // descriptor (a cheap first set of correspondences for detect-warp to verify).
  struct Match {
    uint32_t query;
    int32_t object;
    uint32_t row;
  };
  std::vector<uint32_t> Votes(const Descriptors& query, const std::vector<int>& query_leaves,
                              double ratio, std::vector<Match>* matches = nullptr) const;
  size_t num_objects() const { return a_.num_objects; }
  size_t num_descriptors() const { return a_.object.size(); }

 private:
  // Stop words: leaves holding more than this many times the mean occupied leaf's items.
  // Photo descriptors fall into crowded leaves most often, so those would dominate the cost,
  // and a ratio test among that many near-equal descriptors rarely passes anyway.
  static constexpr double kStopWordFactor = 3.0;
  void SetStopWords();

  Arrays a_;
  uint32_t crowded_ = 0;  // items above which a leaf is a stop word
};

}  // namespace defrecon
