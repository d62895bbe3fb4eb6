#include "recognition/word_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "features/descriptor_distance.h"
#include "util/error.h"

namespace defrecon {

WordMatcher::WordMatcher(int num_nodes, const std::vector<Descriptors>& descriptors,
                         const std::vector<std::vector<int>>& leaves) {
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
  std::vector<uint32_t> leaf_start(count.size(), 0);
  for (size_t i = 1; i < count.size(); ++i) leaf_start[i] = leaf_start[i - 1] + count[i];
  std::vector<int32_t> object(leaf_start.back());
  std::vector<uint8_t> data(object.size() * kDescriptorDim);
  std::vector<uint32_t> fill(leaf_start.begin(), leaf_start.end() - 1);
  for (size_t o = 0; o < leaves.size(); ++o)
    for (size_t r = 0; r < leaves[o].size(); ++r) {
      const uint32_t item = fill[leaves[o][r]]++;
      object[item] = static_cast<int32_t>(o);
      const uint8_t* row = descriptors[o].data() + r * kDescriptorDim;
      std::copy(row, row + kDescriptorDim,
                data.data() + static_cast<size_t>(item) * kDescriptorDim);
    }
  a_.leaf_start = SharedArray<uint32_t>(std::move(leaf_start));
  a_.object = SharedArray<int32_t>(std::move(object));
  a_.data = SharedArray<uint8_t>(std::move(data));
  a_.num_objects = descriptors.size();
  SetStopWords();
}

WordMatcher::WordMatcher(Arrays arrays, const std::string& where) : a_(std::move(arrays)) {
  const auto malformed = [&](const std::string& what) {
    Fail(where, "word matcher", what + " (run 'index-vocab')");
  };
  if (a_.leaf_start.empty()) malformed("no leaf table");
  for (size_t i = 1; i < a_.leaf_start.size(); ++i)
    if (a_.leaf_start[i] < a_.leaf_start[i - 1]) malformed("leaf table not increasing");
  if (a_.leaf_start[0] != 0 || a_.leaf_start.back() != a_.object.size())
    malformed("leaf table does not match the item count");
  if (a_.data.size() != a_.object.size() * kDescriptorDim)
    malformed("descriptor block does not match the item count");
  SetStopWords();
}

void WordMatcher::SetStopWords() {
  size_t occupied = 0;
  for (size_t i = 1; i < a_.leaf_start.size(); ++i)
    occupied += a_.leaf_start[i] > a_.leaf_start[i - 1];
  const double mean = occupied ? static_cast<double>(a_.leaf_start.back()) / occupied : 0.0;
  crowded_ = std::max<uint32_t>(8, static_cast<uint32_t>(std::ceil(kStopWordFactor * mean)));
}

std::vector<uint32_t> WordMatcher::Votes(const Descriptors& query,
                                         const std::vector<int>& query_leaves, double ratio) const {
  std::vector<uint32_t> votes(a_.num_objects, 0);
  if (a_.leaf_start.empty()) return votes;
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
    if (leaf < 0 || leaf + 1 >= static_cast<int>(a_.leaf_start.size())) continue;
    const uint32_t begin = a_.leaf_start[leaf], end = a_.leaf_start[leaf + 1];
    if (end - begin < 2) continue;         // no second nearest to test against
    if (end - begin > crowded_) continue;  // a stop word
    const uint8_t* a = query.data() + static_cast<size_t>(q) * kDescriptorDim;
    uint32_t d1 = std::numeric_limits<uint32_t>::max(), d2 = d1;
    int best = -1;
    for (uint32_t item = begin; item < end; ++item) {
      const uint32_t d =
          SquaredDistance(a, a_.data.data() + static_cast<size_t>(item) * kDescriptorDim);
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = a_.object[item];
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (best >= 0 && static_cast<uint64_t>(best) < a_.num_objects && d1 < ratio2 * d2)
      ++votes[best];
  }
  return votes;
}

}  // namespace defrecon
