#include "recognition/vocab_tree.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstring>
#include <map>
#include <random>
#include <set>

#include "testing.h"
#include "util/error.h"

namespace defrecon {
namespace {

// `clusters` random centres with `per_cluster` noisy descriptors each; labels[i] the cluster.
Descriptors ClusteredDescriptors(int clusters, int per_cluster, double noise, uint64_t seed,
                                 std::vector<int>* labels = nullptr) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> byte(20, 235);
  std::normal_distribution<double> jitter(0, noise);
  Descriptors d(clusters * per_cluster, kDescriptorDim);
  for (int c = 0; c < clusters; ++c) {
    std::vector<int> centre(kDescriptorDim);
    for (int& v : centre) v = byte(rng);
    for (int i = 0; i < per_cluster; ++i) {
      for (int k = 0; k < kDescriptorDim; ++k)
        d(c * per_cluster + i, k) =
            static_cast<uint8_t>(std::clamp<long>(std::lround(centre[k] + jitter(rng)), 0, 255));
      if (labels) labels->push_back(c);
    }
  }
  return d;
}

double BruteDistance(const VocabTree& tree, int node, const uint8_t* x) {
  double sum = 0;
  for (int k = 0; k < kDescriptorDim; ++k) {
    const double diff = tree.centre(node)[k] - x[k];
    sum += diff * diff;
  }
  return sum;
}

TEST(VocabTree, QuantizeIsTheNearestCentreAtEveryLevel) {
  const Descriptors training = ClusteredDescriptors(40, 50, 25.0, 7);
  VocabTreeParams params;
  params.branching = 4;
  params.depth = 3;
  const VocabTree tree = VocabTree::Train(training, params);
  EXPECT_GT(tree.NumLeaves(), 30);
  const Descriptors queries = ClusteredDescriptors(30, 10, 40.0, 99);
  int levels_checked = 0;
  for (Eigen::Index q = 0; q < queries.rows(); ++q) {
    const uint8_t* x = queries.row(q).data();
    const int leaf = tree.Quantize(x);
    // Brute force at every level: descend by the nearest child computed directly.
    int node = 0;
    std::vector<int> path;
    while (tree.node(node).num_children) {
      const VocabTree::Node& n = tree.node(node);
      int best = n.first_child;
      for (int c = n.first_child; c < n.first_child + n.num_children; ++c)
        if (BruteDistance(tree, c, x) < BruteDistance(tree, best, x) - 1e-3) best = c;
      path.push_back(best);
      node = best;
    }
    EXPECT_EQ(node, leaf) << "query " << q;
    // The leaf's ancestors are that path.
    std::vector<int> ancestors;
    for (int a = leaf; a > 0; a = tree.node(a).parent) ancestors.insert(ancestors.begin(), a);
    EXPECT_EQ(ancestors, path);
    levels_checked += static_cast<int>(path.size());
  }
  EXPECT_GE(levels_checked, 2 * queries.rows());
}

TEST(VocabTree, SeparatedClustersGetOneLeafEach) {
  std::vector<int> labels;
  const Descriptors training = ClusteredDescriptors(8, 60, 4.0, 3, &labels);
  VocabTreeParams params;
  params.branching = 8;
  params.depth = 1;
  const VocabTree tree = VocabTree::Train(training, params);
  ASSERT_EQ(tree.NumLeaves(), 8);
  const std::vector<int> words = tree.Quantize(training);
  std::map<int, std::set<int>> leaves_of_cluster, clusters_of_leaf;
  for (size_t i = 0; i < words.size(); ++i) {
    leaves_of_cluster[labels[i]].insert(words[i]);
    clusters_of_leaf[words[i]].insert(labels[i]);
  }
  for (const auto& [c, leaves] : leaves_of_cluster) EXPECT_EQ(leaves.size(), 1u) << c;
  for (const auto& [l, clusters] : clusters_of_leaf) EXPECT_EQ(clusters.size(), 1u) << l;
}

TEST(VocabTree, SameTreeWhateverTheThreadCount) {
  const Descriptors training = ClusteredDescriptors(60, 40, 30.0, 11);
  VocabTreeParams params;
  params.branching = 5;
  std::vector<unsigned char> one, many;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = VocabTree::Train(training, params).Serialize();
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 8);
    many = VocabTree::Train(training, params).Serialize();
  }
  EXPECT_EQ(one, many);
  params.seed = 2;
  EXPECT_NE(VocabTree::Train(training, params).Serialize(), one);
}

TEST(VocabTree, DefaultDepthForADatabaseBoundsTheDescriptorsPerLeaf) {
  // 1000 objects (2.3 M descriptors, 200 000 sampled): depth 4, as for the sample alone.
  EXPECT_EQ(DefaultDepth(200000, 2300000, 10), 4);
  // 10 000 objects: ~1000 per leaf at depth 4, so one more level.
  EXPECT_EQ(DefaultDepth(200000, 10000000, 10), 5);
  EXPECT_EQ(DefaultDepth(1000, 1000, 10), DefaultDepth(1000, 10));
}

TEST(VocabTree, DefaultDepthGivesAboutATenthAsManyLeaves) {
  EXPECT_EQ(DefaultDepth(1000, 10), 2);
  EXPECT_EQ(DefaultDepth(1000000, 10), 5);
  EXPECT_EQ(DefaultDepth(5, 10), 1);
  const Descriptors training = ClusteredDescriptors(100, 30, 30.0, 5);  // 3000 -> ~300 leaves
  VocabTreeParams params;
  params.branching = 7;
  const VocabTree tree = VocabTree::Train(training, params);
  EXPECT_EQ(tree.depth(), DefaultDepth(3000, 7));
  EXPECT_GT(tree.NumLeaves(), 300 / 3);
  EXPECT_LT(tree.NumLeaves(), 300 * 3);
}

TEST(VocabTree, SerializationRoundTripsAndRejectsGarbage) {
  const Descriptors training = ClusteredDescriptors(20, 20, 30.0, 1);
  VocabTreeParams params;
  params.branching = 3;
  params.depth = 3;
  const VocabTree tree = VocabTree::Train(training, params);
  const VocabTree back = VocabTree::Deserialize(tree.Serialize(), "db");
  EXPECT_EQ(back.num_nodes(), tree.num_nodes());
  EXPECT_EQ(back.Quantize(training), tree.Quantize(training));
  std::vector<unsigned char> blob = tree.Serialize();
  blob.pop_back();
  EXPECT_THROW(VocabTree::Deserialize(blob, "db"), Error);
  EXPECT_THROW(VocabTree::Deserialize({1, 2, 3}, "db"), Error);
}

// fuzz_index: a node's first_child + num_children overflowed int (undefined behaviour) before
// it was compared with the node count; refused naming the field and the node.
TEST(VocabTree, ChildLinksPastTheEndAreRefusedWithoutOverflow) {
  VocabTreeParams params;
  params.branching = 3;
  params.depth = 2;
  std::vector<unsigned char> blob =
      VocabTree::Train(ClusteredDescriptors(10, 10, 30.0, 2), params).Serialize();
  const int32_t huge = 0x7fffff00;
  std::memcpy(blob.data() + 20 + 4, &huge, sizeof(huge));  // node 0: first_child
  std::memcpy(blob.data() + 20 + 8, &huge, sizeof(huge));  // node 0: num_children
  testing::ExpectError([&] { VocabTree::Deserialize(blob, "db"); }, "db: vocab_tree.data: node 0");
}

}  // namespace
}  // namespace defrecon
