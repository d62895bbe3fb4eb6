#include "recognition/word_matcher.h"

#include <gtest/gtest.h>

#include <random>

namespace defrecon {
namespace {

Descriptors Random(int rows, std::mt19937& rng) {
  std::uniform_int_distribution<int> byte(0, 255);
  Descriptors d(rows, kDescriptorDim);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < kDescriptorDim; ++c) d(r, c) = static_cast<uint8_t>(byte(rng));
  return d;
}

TEST(WordMatcher, VotesEqualABruteForceSearchOfEachLeaf) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> leaf_of(1, 6);
  std::vector<Descriptors> objects;
  std::vector<std::vector<int>> leaves;
  for (int o = 0; o < 3; ++o) {
    objects.push_back(Random(40 + 10 * o, rng));
    leaves.emplace_back();
    for (int r = 0; r < objects.back().rows(); ++r) leaves.back().push_back(leaf_of(rng));
  }
  leaves[2][0] = 7;  // alone in its leaf: never counts
  const WordMatcher matcher(8, objects, leaves);
  // Queries: noisy copies of object 1's descriptors in their leaves, and random ones.
  Descriptors query = Random(60, rng);
  std::vector<int> query_leaves;
  std::normal_distribution<double> noise(0, 4);
  for (int q = 0; q < query.rows(); ++q) {
    if (q < 30) {
      for (int c = 0; c < kDescriptorDim; ++c)
        query(q, c) = static_cast<uint8_t>(std::clamp(objects[1](q, c) + noise(rng), 0.0, 255.0));
      query_leaves.push_back(leaves[1][q]);
    } else {
      query_leaves.push_back(q == 59 ? 7 : leaf_of(rng));
    }
  }
  for (double ratio : {0.6, 0.8, 1.0}) {
    std::vector<uint32_t> expected(3, 0);
    for (int q = 0; q < query.rows(); ++q) {
      std::vector<std::pair<double, int>> candidates;
      for (int o = 0; o < 3; ++o)
        for (int r = 0; r < objects[o].rows(); ++r)
          if (leaves[o][r] == query_leaves[q])
            candidates.emplace_back(
                (query.row(q).cast<double>() - objects[o].row(r).cast<double>()).squaredNorm(), o);
      std::sort(candidates.begin(), candidates.end());
      if (candidates.size() >= 2 && candidates[0].first < ratio * ratio * candidates[1].first)
        ++expected[candidates[0].second];
    }
    EXPECT_EQ(matcher.Votes(query, query_leaves, ratio), expected) << "ratio " << ratio;
  }
  // The noisy copies find their object; random descriptors rarely pass the test.
  const auto votes = matcher.Votes(query, query_leaves, 0.8);
  EXPECT_GE(votes[1], 25u);
  EXPECT_LE(votes[0] + votes[2], 5u);
}

TEST(WordMatcher, CrowdedLeavesAreStopWords) {
  // Leaf 1 holds 100 descriptors, leaves 2-21 three each: the mean occupied leaf has 160 / 21
  // items, and leaf 1 is past three times that.
  std::mt19937 rng(5);
  const Descriptors d = Random(160, rng);
  std::vector<int> leaves;
  for (int r = 0; r < 160; ++r) leaves.push_back(r < 100 ? 1 : 2 + (r - 100) / 3);
  const WordMatcher matcher(32, {d}, {leaves});
  // Exact copies of a descriptor of each kind of leaf.
  Descriptors query(2, kDescriptorDim);
  query.row(0) = d.row(5);    // in the crowded leaf
  query.row(1) = d.row(120);  // in an ordinary one
  EXPECT_EQ(matcher.Votes(query, {1, leaves[120]}, 0.8), std::vector<uint32_t>{1});
  EXPECT_EQ(matcher.Votes(query.topRows(1), {1}, 0.8), std::vector<uint32_t>{0});
}

TEST(WordMatcher, RejectsMismatchedInputs) {
  std::mt19937 rng(1);
  const std::vector<Descriptors> objects = {Random(3, rng)};
  EXPECT_THROW(WordMatcher(4, objects, {{1, 2}}), std::exception);
  EXPECT_THROW(WordMatcher(4, objects, {{1, 2, 9}}), std::exception);
  EXPECT_THROW(WordMatcher(4, objects, {}), std::exception);
}

}  // namespace
}  // namespace defrecon
