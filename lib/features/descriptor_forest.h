#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "features/features.h"

namespace defrecon {

// Descriptors a forest leaf holds at most: the one default of ForestOptions and of
// detect-warp's MatchOptions, the size the pipelines and the README's figures were run with.
inline constexpr int kDefaultLeafSize = 16;

struct ForestOptions {
  int trees = 4;                     // randomized kd-trees searched together
  int leaf_size = kDefaultLeafSize;  // scanned together
  uint64_t seed = 0x5eed;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The two nearest descriptors a search found (squared L2 distances; -1 when not found).
struct Nearest2 {
  int first = -1, second = -1;
  uint32_t first_distance = std::numeric_limits<uint32_t>::max();
  uint32_t second_distance = std::numeric_limits<uint32_t>::max();
};

// Approximate nearest neighbours of byte descriptors: FLANN's randomized kd-forest (split on
// one of the five highest-variance dimensions, best-bin-first search shared by all trees, a
// budget of descriptors examined), with median splits, leaves of several descriptors stored
// contiguously and compared with SIMD, and a branch queue no longer than the leaves the
// budget can still open. FLANN's one-descriptor leaves spend most of a search walking the
// trees and its heap; here the budget goes to distances (bench_warp compares the two, time
// and recall). Built deterministically from the seed; searching is const and safe
// concurrently.
class DescriptorForest {
 public:
  DescriptorForest(const Descriptors& data, const ForestOptions& options);
  // For every query row: the two nearest found after examining about `checks` descriptors
  // (whole leaves; the search also stops when no unexplored branch can hold a closer one).
  std::vector<Nearest2> Search(const Descriptors& queries, int checks) const;
  size_t size() const { return size_; }

 private:
  struct Node {
    int32_t dim = -1;      // split dimension; -1 for a leaf
    float split = 0;       // inner: go left when q[dim] < split
    int32_t a = 0, b = 0;  // inner: children; leaf: [a, b) rows of the tree's order
  };
  struct Tree {
    std::vector<Node> nodes;    // nodes[0] is the root
    std::vector<int32_t> ids;   // data row of each position
    std::vector<uint8_t> data;  // descriptors in leaf order, kDescriptorDim bytes each
  };
  struct Branch {
    float bound;
    int32_t tree, node;
  };
  int32_t Build(Tree& tree, const Descriptors& data, int begin, int end, uint64_t& rng);
  void Descend(int tree, int32_t node, float bound, const uint8_t* q, int checks,
               std::vector<Branch>& queue, Nearest2& best, int& checked) const;

  ForestOptions options_;
  size_t size_ = 0;
  int min_leaf_ = 1 << 30;  // fewest descriptors in any leaf
  std::vector<Tree> trees_;
};

}  // namespace defrecon
