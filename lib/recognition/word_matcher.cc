#include "recognition/word_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "features/descriptor_distance.h"
#include "util/error.h"

namespace defrecon {

WordMatcher::WordMatcher(int num_nodes, const std::vector<Descriptors>& descriptors,
                         const std::vector<std::vector<int>>& leaves)
    : num_objects_(descriptors.size()) {
  if (descriptors.size() != leaves.size())
    Fail("WordMatcher", "leaves", "expected one leaf list per object");
  std::vector<uint32_t> count(static_cast<size_t>(num_nodes) + 1, 0);
  for (size_t o = 0; o < leaves.size(); ++o) {
    if (leaves[o].size() != static_cast<size_t>(descriptors[o].rows()))
      Fail("WordMatcher", "leaves", "expected one leaf per descriptor");
    for (int leaf : leaves[o]) {
      if (leaf < 0 || leaf >= num_nodes) Fail("WordMatcher", "leaves", "leaf out of the tree");
      ++count[leaf + 1];
    }
  }
  leaf_start_.assign(count.size(), 0);
  for (size_t i = 1; i < count.size(); ++i) leaf_start_[i] = leaf_start_[i - 1] + count[i];
  size_t occupied = 0;
  for (size_t i = 1; i < count.size(); ++i) occupied += count[i] > 0;
  const double mean = occupied ? static_cast<double>(leaf_start_.back()) / occupied : 0.0;
  crowded_ = std::max<uint32_t>(8, static_cast<uint32_t>(std::ceil(kStopWordFactor * mean)));
  object_.resize(leaf_start_.back());
  data_.resize(object_.size() * kDescriptorDim);
  std::vector<uint32_t> fill(leaf_start_.begin(), leaf_start_.end() - 1);
  for (size_t o = 0; o < leaves.size(); ++o)
    for (size_t r = 0; r < leaves[o].size(); ++r) {
      const uint32_t item = fill[leaves[o][r]]++;
      object_[item] = static_cast<int32_t>(o);
      const uint8_t* row = descriptors[o].data() + r * kDescriptorDim;
      std::copy(row, row + kDescriptorDim,
                data_.data() + static_cast<size_t>(item) * kDescriptorDim);
    }
}

std::vector<uint32_t> WordMatcher::Votes(const Descriptors& query,
                                         const std::vector<int>& query_leaves, double ratio) const {
  std::vector<uint32_t> votes(num_objects_, 0);
  if (leaf_start_.empty()) return votes;
  const double ratio2 = ratio * ratio;
  // Queries in leaf order: the database side is then read front to back, once per leaf (the
  // 1000-object benchmark holds 19 MB of descriptors; random leaf order was memory-bound).
  std::vector<uint32_t> order(query_leaves.size());
  for (uint32_t q = 0; q < order.size(); ++q) order[q] = q;
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return query_leaves[a] != query_leaves[b] ? query_leaves[a] < query_leaves[b] : a < b;
  });
  for (const uint32_t q : order) {
    const int leaf = query_leaves[q];
    if (leaf < 0 || leaf + 1 >= static_cast<int>(leaf_start_.size())) continue;
    const uint32_t begin = leaf_start_[leaf], end = leaf_start_[leaf + 1];
    if (end - begin < 2) continue;         // no second nearest to test against
    if (end - begin > crowded_) continue;  // a stop word
    const uint8_t* a = query.data() + static_cast<size_t>(q) * kDescriptorDim;
    uint32_t d1 = std::numeric_limits<uint32_t>::max(), d2 = d1;
    int best = -1;
    for (uint32_t item = begin; item < end; ++item) {
      const uint32_t d =
          SquaredDistance(a, data_.data() + static_cast<size_t>(item) * kDescriptorDim);
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = object_[item];
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (best >= 0 && d1 < ratio2 * d2) ++votes[best];
  }
  return votes;
}

}  // namespace defrecon
