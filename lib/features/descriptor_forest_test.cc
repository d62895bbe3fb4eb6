#include "features/descriptor_forest.h"

#include <gtest/gtest.h>

#include <random>

#include "clustered_descriptors.h"
#include "features/descriptor_distance.h"

namespace defrecon {
namespace {

// Half the queries are noisy copies of data rows, half are new draws.
Descriptors Queries(const Descriptors& data, int rows, uint32_t seed) {
  std::mt19937 rng(seed);
  Descriptors q = ClusteredDescriptors(rows, 300, 12, rng);
  for (int r = 0; r < rows; r += 2) CopyWithNoise(data.row(r * 3).data(), 6, rng, q.row(r).data());
  return q;
}

Descriptors Clustered(int rows, int clusters, uint32_t seed) {
  std::mt19937 rng(seed);
  return ClusteredDescriptors(rows, clusters, 12, rng);
}

Nearest2 Exhaustive(const Descriptors& data, const uint8_t* q) {
  Nearest2 best;
  for (int j = 0; j < data.rows(); ++j) {
    const uint32_t d = SquaredDistance(q, data.row(j).data());
    if (d < best.first_distance) {
      best.second = best.first;
      best.second_distance = best.first_distance;
      best.first = j;
      best.first_distance = d;
    } else if (d < best.second_distance) {
      best.second = j;
      best.second_distance = d;
    }
  }
  return best;
}

// The share of queries whose nearest neighbour the forest found.
double Recall(const DescriptorForest& forest, const Descriptors& data, const Descriptors& q,
              int checks) {
  const std::vector<Nearest2> found = forest.Search(q, checks);
  int same = 0;
  for (int r = 0; r < q.rows(); ++r)
    same += found[static_cast<size_t>(r)].first_distance ==
            Exhaustive(data, q.row(r).data()).first_distance;
  return static_cast<double>(same) / static_cast<double>(q.rows());
}

TEST(DescriptorForest, ReportsTwoDistinctNeighboursWithTheirTrueDistances) {
  const Descriptors data = Clustered(3000, 300, 1);
  const Descriptors q = Queries(data, 400, 2);
  const DescriptorForest forest(data, {});
  const std::vector<Nearest2> found = forest.Search(q, 64);
  ASSERT_EQ(found.size(), 400u);
  for (int r = 0; r < q.rows(); ++r) {
    const Nearest2& n = found[static_cast<size_t>(r)];
    ASSERT_GE(n.first, 0);
    ASSERT_GE(n.second, 0);
    EXPECT_NE(n.first, n.second);
    EXPECT_LE(n.first_distance, n.second_distance);
    EXPECT_EQ(n.first_distance, SquaredDistance(q.row(r).data(), data.row(n.first).data()));
    EXPECT_EQ(n.second_distance, SquaredDistance(q.row(r).data(), data.row(n.second).data()));
  }
}

TEST(DescriptorForest, RecallGrowsWithTheBudgetAndNoisyCopiesAreFound) {
  const Descriptors data = Clustered(3000, 300, 3);
  const Descriptors q = Queries(data, 400, 4);
  const DescriptorForest forest(data, {});
  const double r32 = Recall(forest, data, q, 32), r128 = Recall(forest, data, q, 128),
               r1024 = Recall(forest, data, q, 1024);
  // New draws far from every cluster of the data have no clear nearest neighbour (found
  // ~3%, 10%, 34%); a larger budget finds more of them.
  EXPECT_LT(r32, r128);
  EXPECT_LT(r128, r1024);
  // Noisy copies of data rows (even queries) are found at the default budget.
  const std::vector<Nearest2> found = forest.Search(q, 128);
  int copies = 0;
  for (int r = 0; r < q.rows(); r += 2) copies += found[static_cast<size_t>(r)].first == r * 3;
  EXPECT_GE(copies, 195) << "of 200";
}

TEST(DescriptorForest, OneLeafIsAnExhaustiveSearch) {
  const Descriptors data = Clustered(500, 50, 5);
  const Descriptors q = Queries(data, 100, 6);
  ForestOptions o;
  o.trees = 1;
  o.leaf_size = 500;
  const std::vector<Nearest2> found = DescriptorForest(data, o).Search(q, 1);
  for (int r = 0; r < q.rows(); ++r) {
    const Nearest2 e = Exhaustive(data, q.row(r).data());
    EXPECT_EQ(found[static_cast<size_t>(r)].first_distance, e.first_distance);
    EXPECT_EQ(found[static_cast<size_t>(r)].second_distance, e.second_distance);
  }
}

TEST(DescriptorForest, SameSeedSameTreesWhateverTheOrderOfQueries) {
  const Descriptors data = Clustered(2000, 200, 7);
  const Descriptors q = Queries(data, 200, 8);
  const std::vector<Nearest2> a = DescriptorForest(data, {}).Search(q, 96);
  const std::vector<Nearest2> b = DescriptorForest(data, {}).Search(q, 96);
  // One query alone gets the answer it got among the others.
  const std::vector<Nearest2> alone = DescriptorForest(data, {}).Search(q.middleRows(17, 1), 96);
  for (size_t r = 0; r < a.size(); ++r) {
    EXPECT_EQ(a[r].first, b[r].first);
    EXPECT_EQ(a[r].second, b[r].second);
  }
  EXPECT_EQ(alone[0].first, a[17].first);
  EXPECT_EQ(alone[0].second, a[17].second);
}

TEST(DescriptorForest, IdenticalRowsTinySetsAndBadOptions) {
  Descriptors same(100, kDescriptorDim);
  same.setConstant(7);
  const std::vector<Nearest2> s = DescriptorForest(same, {}).Search(same.topRows(3), 128);
  for (const Nearest2& n : s) {
    EXPECT_EQ(n.first_distance, 0u);
    EXPECT_EQ(n.second_distance, 0u);
    EXPECT_NE(n.first, n.second);
  }
  const Descriptors one = same.topRows(1);
  const std::vector<Nearest2> o = DescriptorForest(one, {}).Search(same.topRows(1), 128);
  EXPECT_EQ(o[0].first, 0);
  EXPECT_EQ(o[0].second, -1);
  const Descriptors none(0, kDescriptorDim);
  EXPECT_EQ(DescriptorForest(none, {}).Search(same.topRows(2), 128)[1].first, -1);
  ForestOptions bad;
  bad.trees = 0;
  EXPECT_THROW(DescriptorForest(same, bad), std::exception);
  bad = {};
  bad.leaf_size = 0;
  EXPECT_THROW(DescriptorForest(same, bad), std::exception);
}

}  // namespace
}  // namespace defrecon
