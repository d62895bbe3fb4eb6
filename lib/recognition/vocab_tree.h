#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "features/features.h"

namespace defrecon {

// Bumped whenever the tree blob or the object_words blob changes; an index of another
// version is refused with a message to run index-vocab.
// 2: object_words holds every descriptor's leaf (it held word counts in 1).
inline constexpr int kVocabFormatVersion = 2;

struct VocabTreeParams {
  int branching = 10;
  // Levels below the root; 0 chooses it so that the leaves number about a tenth of the
  // training descriptors.
  int depth = 0;
  uint64_t seed = 1;
  // Lloyd iterations per node (stops earlier when no assignment changes).
  int iterations = 10;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The depth giving about n / 10 leaves with branching k (at least 1).
int DefaultDepth(size_t num_descriptors, int branching);
// What index-vocab trains when no depth is given: the depth above for the training sample,
// or deeper when that leaves more than kMaxMeanLeafItems of all `total` descriptors per leaf
// on average
// (the word matcher compares each photo descriptor with its whole leaf, so crowded leaves
// cost time and make a photo touch most of the index).
inline constexpr size_t kMaxMeanLeafItems = 500;
int DefaultDepth(size_t training, size_t total, int branching);

// Hierarchical k-means vocabulary tree (Nistér & Stewénius 2006). Nodes are numbered
// breadth-first from the root (0); the children of a node are consecutive, so their centres
// form one block of rows. A leaf is a visual word, named by its node id.
class VocabTree {
 public:
  struct Node {
    int32_t parent = -1;
    int32_t first_child = 0;
    int32_t num_children = 0;  // 0: a leaf
  };

  VocabTree() = default;
  // k-means++ seeding, TBB-parallel; the same result for a seed whatever the thread count.
  static VocabTree Train(const Descriptors& training, const VocabTreeParams& params);

  int branching() const { return branching_; }
  int depth() const { return depth_; }
  int num_nodes() const { return static_cast<int>(nodes_.size()); }
  int NumLeaves() const;
  const Node& node(int id) const { return nodes_[id]; }
  // Centre of a node other than the root, in descriptor units (0..255).
  Eigen::Map<const Eigen::Matrix<float, 1, kDescriptorDim>> centre(int id) const {
    return Eigen::Map<const Eigen::Matrix<float, 1, kDescriptorDim>>(centres_.row(id).data());
  }

  // The leaf reached by descending to the nearest child centre at every level (ties: the
  // lower node id).
  int Quantize(const uint8_t* descriptor) const;
  std::vector<int> Quantize(const Descriptors& descriptors) const;

  // Blob of the vocab_tree.data column, little-endian:
  //   char[8] "DRVOCAB\0" | int32 branching | int32 depth | int32 num_nodes
  //   | num_nodes x int32[3] (parent, first_child, num_children)
  //   | num_nodes x float32[128] centres (the root's is zero)
  std::vector<unsigned char> Serialize() const;
  // Fails naming `where` on a malformed blob.
  static VocabTree Deserialize(const std::vector<unsigned char>& blob, const std::string& where);
  static VocabTree Deserialize(const unsigned char* data, size_t size, const std::string& where);

 private:
  using CentreMatrix = Eigen::Matrix<float, Eigen::Dynamic, kDescriptorDim, Eigen::RowMajor>;

  int branching_ = 0;
  int depth_ = 0;
  std::vector<Node> nodes_;
  CentreMatrix centres_;
};

}  // namespace defrecon
