#include "recognition/inverted_index.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "util/error.h"

namespace defrecon {
namespace {

VocabTree RandomTree(int branching, int depth, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Descriptors d(4000, kDescriptorDim);
  for (Eigen::Index i = 0; i < d.rows(); ++i)
    for (int k = 0; k < kDescriptorDim; ++k) d(i, k) = static_cast<uint8_t>(rng() % 256);
  VocabTreeParams params;
  params.branching = branching;
  params.depth = depth;
  params.iterations = 3;
  return VocabTree::Train(d, params);
}

std::vector<int> Leaves(const VocabTree& tree) {
  std::vector<int> leaves;
  for (int i = 0; i < tree.num_nodes(); ++i)
    if (tree.node(i).num_children == 0) leaves.push_back(i);
  return leaves;
}

// Words drawn from a subset of leaves, so objects differ in which nodes they reach.
WordCounts RandomWords(const std::vector<int>& leaves, int draws, std::mt19937_64& rng) {
  const size_t offset = rng() % leaves.size();
  const size_t span = 1 + rng() % (leaves.size() / 2);
  std::vector<int> picked;
  for (int i = 0; i < draws; ++i) picked.push_back(leaves[(offset + rng() % span) % leaves.size()]);
  return CountWords(picked);
}

std::vector<WordCounts> RandomObjects(const std::vector<int>& leaves, int count, int draws,
                                      std::mt19937_64& rng) {
  std::vector<WordCounts> objects;
  for (int o = 0; o < count; ++o) objects.push_back(RandomWords(leaves, draws, rng));
  return objects;
}

TEST(InvertedIndex, WeightsAreLogOfObjectsOverObjectsThroughTheNode) {
  const VocabTree tree = RandomTree(3, 2, 1);
  const std::vector<int> leaves = Leaves(tree);
  ASSERT_EQ(leaves.size(), 9u);
  // Leaves 4.. are children of nodes 1, 2, 3 (breadth-first numbering).
  const int a = tree.node(1).first_child, b = tree.node(2).first_child;
  const std::vector<WordCounts> objects = {{{a, 2}}, {{a, 1}, {b, 5}}, {{b, 1}}, {{b + 1, 1}}};
  const InvertedIndex index(tree, objects);
  EXPECT_NEAR(index.weight(a), std::log(4.0 / 2), 1e-12);
  EXPECT_NEAR(index.weight(b), std::log(4.0 / 2), 1e-12);
  EXPECT_NEAR(index.weight(b + 1), std::log(4.0 / 1), 1e-12);
  EXPECT_NEAR(index.weight(1), std::log(4.0 / 2), 1e-12);  // objects 0 and 1
  EXPECT_NEAR(index.weight(2), std::log(4.0 / 3), 1e-12);  // objects 1, 2, 3
  EXPECT_EQ(index.weight(3), 0.0);                         // no object: no weight
}

TEST(InvertedIndex, ScoresEqualTheDenseL1Computation) {
  const VocabTree tree = RandomTree(4, 3, 2);
  const std::vector<int> leaves = Leaves(tree);
  std::mt19937_64 rng(5);
  std::vector<WordCounts> objects;
  for (int o = 0; o < 40; ++o) objects.push_back(RandomWords(leaves, 5 + rng() % 200, rng));
  const InvertedIndex index(tree, objects);
  for (int trial = 0; trial < 20; ++trial) {
    const WordCounts query = RandomWords(leaves, 1 + rng() % 300, rng);
    const std::vector<double> scores = index.Score(query);
    ASSERT_EQ(scores.size(), objects.size());
    const Eigen::VectorXd q = index.DenseVector(query);
    ASSERT_NEAR(q.lpNorm<1>(), 1.0, 1e-9);
    for (size_t o = 0; o < objects.size(); ++o) {
      // Direct dense tf-idf vectors: d_i = m_i w_i with m_i summed over the leaves below i.
      Eigen::VectorXd d = Eigen::VectorXd::Zero(tree.num_nodes());
      for (const auto& [leaf, count] : objects[o])
        for (int n = leaf; n > 0; n = tree.node(n).parent) d[n] += count * index.weight(n);
      d /= d.lpNorm<1>();
      EXPECT_NEAR(scores[o], 1.0 - (q - d).lpNorm<1>() / 2, 1e-6) << "object " << o;
    }
  }
}

TEST(InvertedIndex, FirstLevelDropsTheUpperLevelsOnly) {
  const VocabTree tree = RandomTree(3, 3, 6);
  const std::vector<int> leaves = Leaves(tree);
  std::mt19937_64 rng(9);
  const std::vector<WordCounts> objects = RandomObjects(leaves, 12, 50, rng);
  const InvertedIndex all(tree, objects), fine(tree, objects, 3);
  for (int i = 1; i < tree.num_nodes(); ++i) {
    int level = 0;
    for (int n = i; n > 0; n = tree.node(n).parent) ++level;
    if (level < 3) {
      EXPECT_EQ(fine.weight(i), 0.0) << i;
    } else {
      EXPECT_EQ(fine.weight(i), all.weight(i)) << i;
    }
  }
  const WordCounts query = RandomWords(leaves, 80, rng);
  const std::vector<double> scores = fine.Score(query);
  const Eigen::VectorXd q = fine.DenseVector(query);
  for (size_t o = 0; o < objects.size(); ++o)
    EXPECT_NEAR(scores[o], 1.0 - (q - fine.DenseVector(objects[o])).lpNorm<1>() / 2, 1e-6);
}

TEST(InvertedIndex, AnObjectMatchesItselfBest) {
  const VocabTree tree = RandomTree(4, 3, 3);
  const std::vector<int> leaves = Leaves(tree);
  std::mt19937_64 rng(8);
  const std::vector<WordCounts> objects = RandomObjects(leaves, 30, 100, rng);
  const InvertedIndex index(tree, objects);
  for (size_t o = 0; o < objects.size(); ++o) {
    const std::vector<double> s = index.Score(objects[o]);
    EXPECT_NEAR(s[o], 1.0, 1e-6);
    EXPECT_EQ(std::max_element(s.begin(), s.end()) - s.begin(), static_cast<long>(o));
  }
  EXPECT_EQ(index.Score({}), std::vector<double>(objects.size(), 0.0));
}

TEST(InvertedIndex, LeafBlobsRoundTripAndAreValidated) {
  const VocabTree tree = RandomTree(3, 2, 4);
  const std::vector<int> leaves = Leaves(tree);
  const std::vector<int> per_descriptor = {leaves[4], leaves[0], leaves[8], leaves[4]};
  const auto read = [&](const std::vector<unsigned char>& blob, size_t expected) {
    return DeserializeLeaves(blob.data(), blob.size(), tree, expected, "db");
  };
  EXPECT_EQ(read(SerializeLeaves(per_descriptor), 4), per_descriptor);
  EXPECT_THROW(read(SerializeLeaves(per_descriptor), 5), Error);  // not the descriptor count
  EXPECT_THROW(read(SerializeLeaves({1}), 1), Error);             // an inner node
  EXPECT_THROW(read(SerializeLeaves({tree.num_nodes()}), 1), Error);
  std::vector<unsigned char> blob = SerializeLeaves(per_descriptor);
  blob.pop_back();
  EXPECT_THROW(read(blob, 4), Error);
}

}  // namespace
}  // namespace defrecon
