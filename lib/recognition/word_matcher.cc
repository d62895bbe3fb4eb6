#include "recognition/word_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "features/descriptor_distance.h"
#include "util/error.h"

namespace defrecon {

namespace {

// The leaf counts of new objects' descriptors, checked against the tree's node count.
void CountLeaves(int num_nodes, const std::vector<Descriptors>& descriptors,
                 const std::vector<std::vector<int>>& leaves, std::vector<uint32_t>& count) {
  if (descriptors.size() != leaves.size())
    Fail("WordMatcher", "leaves", "expected one leaf list per object");
  for (size_t o = 0; o < leaves.size(); ++o) {
    if (leaves[o].size() != static_cast<size_t>(descriptors[o].rows()))
      Fail("WordMatcher", "leaves", "expected one leaf per descriptor");
    for (int leaf : leaves[o]) {
      if (leaf < 0 || leaf >= num_nodes) Fail("WordMatcher", "leaves", "leaf out of the tree");
      ++count[leaf + 1];
    }
  }
}

}  // namespace

WordMatcher::WordMatcher(int num_nodes, const std::vector<Descriptors>& descriptors,
                         const std::vector<std::vector<int>>& leaves) {
  std::vector<uint32_t> count(static_cast<size_t>(num_nodes) + 1, 0);
  CountLeaves(num_nodes, descriptors, leaves, count);
  std::vector<uint32_t> leaf_start(count.size(), 0);
  for (size_t i = 1; i < count.size(); ++i) leaf_start[i] = leaf_start[i - 1] + count[i];
  std::vector<int32_t> object(leaf_start.back());
  std::vector<uint32_t> row(object.size());
  std::vector<uint8_t> data(object.size() * kDescriptorDim);
  std::vector<uint32_t> fill(leaf_start.begin(), leaf_start.end() - 1);
  for (size_t o = 0; o < leaves.size(); ++o)
    for (size_t r = 0; r < leaves[o].size(); ++r) {
      const uint32_t item = fill[leaves[o][r]]++;
      object[item] = static_cast<int32_t>(o);
      row[item] = static_cast<uint32_t>(r);
      const uint8_t* bytes = descriptors[o].data() + r * kDescriptorDim;
      std::copy(bytes, bytes + kDescriptorDim,
                data.data() + static_cast<size_t>(item) * kDescriptorDim);
    }
  a_.leaf_start = SharedArray<uint32_t>(std::move(leaf_start));
  a_.object = SharedArray<int32_t>(std::move(object));
  a_.row = SharedArray<uint32_t>(std::move(row));
  a_.data = SharedArray<uint8_t>(std::move(data));
  a_.num_objects = descriptors.size();
  SetStopWords();
}

WordMatcher::Layout WordMatcher::MergedLayout(const WordMatcher& previous,
                                              const std::vector<bool>& kept,
                                              const std::vector<Descriptors>& descriptors,
                                              const std::vector<std::vector<int>>& leaves) {
  const Arrays& p = previous.a_;
  if (kept.size() != p.num_objects || p.leaf_start.empty())
    Fail("WordMatcher", "kept", "expected one flag per object of the previous matcher");
  const int num_nodes = static_cast<int>(p.leaf_start.size()) - 1;
  std::vector<int32_t> renumbered(kept.size(), -1);
  int32_t kept_objects = 0;
  for (size_t o = 0; o < kept.size(); ++o)
    if (kept[o]) renumbered[o] = kept_objects++;
  const auto kept_object = [&](uint32_t item) {
    const int32_t o = p.object[item];
    return o >= 0 && static_cast<uint64_t>(o) < p.num_objects ? renumbered[o] : -1;
  };
  std::vector<uint32_t> count(p.leaf_start.size(), 0);
  for (int leaf = 0; leaf < num_nodes; ++leaf)
    for (uint32_t item = p.leaf_start[leaf]; item < p.leaf_start[leaf + 1]; ++item)
      count[leaf + 1] += kept_object(item) >= 0;
  CountLeaves(num_nodes, descriptors, leaves, count);
  Layout out;
  out.num_objects = static_cast<uint64_t>(kept_objects) + descriptors.size();
  out.leaf_start.assign(count.size(), 0);
  for (size_t i = 1; i < count.size(); ++i) out.leaf_start[i] = out.leaf_start[i - 1] + count[i];
  out.object.resize(out.leaf_start.back());
  out.row.resize(out.object.size());
  // The new objects' descriptors by leaf (by object, then descriptor, within a leaf).
  std::vector<uint32_t> new_start(count.size(), 0);
  for (const auto& l : leaves)
    for (int leaf : l) ++new_start[leaf + 1];
  for (size_t i = 1; i < new_start.size(); ++i) new_start[i] += new_start[i - 1];
  struct Added {
    int32_t object;
    uint32_t row;
    const uint8_t* bytes;
  };
  std::vector<Added> added(new_start.back());
  std::vector<uint32_t> fill(new_start.begin(), new_start.end() - 1);
  for (size_t o = 0; o < leaves.size(); ++o)
    for (size_t r = 0; r < leaves[o].size(); ++r)
      added[fill[leaves[o][r]]++] = {kept_objects + static_cast<int32_t>(o),
                                     static_cast<uint32_t>(r),
                                     descriptors[o].data() + r * kDescriptorDim};
  // Per leaf the kept items first, in their order, then the new ones: the order the first
  // constructor gives, since new objects come last. Adjacent bytes join into one piece.
  const auto append = [&](const uint8_t* bytes) {
    if (!out.data.empty() && out.data.back().first + out.data.back().second == bytes) {
      out.data.back().second += kDescriptorDim;
    } else {
      out.data.emplace_back(bytes, kDescriptorDim);
    }
  };
  uint32_t to = 0;
  for (int leaf = 0; leaf < num_nodes; ++leaf) {
    for (uint32_t item = p.leaf_start[leaf]; item < p.leaf_start[leaf + 1]; ++item) {
      const int32_t o = kept_object(item);
      if (o < 0) continue;
      out.row[to] = p.row[item];
      out.object[to++] = o;
      append(p.data.data() + static_cast<size_t>(item) * kDescriptorDim);
    }
    for (uint32_t a = new_start[leaf]; a < new_start[leaf + 1]; ++a) {
      out.row[to] = added[a].row;
      out.object[to++] = added[a].object;
      append(added[a].bytes);
    }
  }
  return out;
}

WordMatcher::WordMatcher(Layout layout) {
  std::vector<uint8_t> data;
  data.reserve(layout.object.size() * kDescriptorDim);
  for (const auto& [bytes, size] : layout.data) data.insert(data.end(), bytes, bytes + size);
  if (data.size() != layout.object.size() * kDescriptorDim)
    Fail("WordMatcher", "layout", "descriptor pieces do not match the item count");
  a_.leaf_start = SharedArray<uint32_t>(std::move(layout.leaf_start));
  if (layout.row.size() != layout.object.size())
    Fail("WordMatcher", "layout", "row count does not match the item count");
  a_.object = SharedArray<int32_t>(std::move(layout.object));
  a_.row = SharedArray<uint32_t>(std::move(layout.row));
  a_.data = SharedArray<uint8_t>(std::move(data));
  a_.num_objects = layout.num_objects;
  SetStopWords();
}

std::vector<std::vector<std::pair<int32_t, uint32_t>>> WordMatcher::ObjectWords() const {
  std::vector<std::vector<std::pair<int32_t, uint32_t>>> words(a_.num_objects);
  for (size_t leaf = 0; leaf + 1 < a_.leaf_start.size(); ++leaf)
    for (uint32_t item = a_.leaf_start[leaf]; item < a_.leaf_start[leaf + 1]; ++item) {
      const int32_t o = a_.object[item];
      if (o < 0 || static_cast<uint64_t>(o) >= a_.num_objects) continue;
      auto& w = words[o];
      if (w.empty() || w.back().first != static_cast<int32_t>(leaf)) {
        w.emplace_back(static_cast<int32_t>(leaf), 1);
      } else {
        ++w.back().second;
      }
    }
  return words;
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
  if (a_.row.size() != a_.object.size()) malformed("row table does not match the item count");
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
                                         const std::vector<int>& query_leaves, double ratio,
                                         std::vector<Match>* matches) const {
  std::vector<uint32_t> votes(a_.num_objects, 0);
  if (matches) matches->clear();
  if (a_.leaf_start.empty()) return votes;
  const double ratio2 = ratio * ratio;
  // Queries in leaf order: the database side is then read front to back, once per leaf (the
  // 1000-object benchmark holds 19 MB of descriptors; random leaf order was memory-bound).
  std::vector<uint32_t> order(query_leaves.size());
  for (uint32_t q = 0; q < order.size(); ++q) order[q] = q;
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return query_leaves[a] != query_leaves[b] ? query_leaves[a] < query_leaves[b] : a < b;
  });
  // Mapped pages are let go every kReleaseBytes of progress (queries go by leaf, so through the
  // blocks in file order); the kernel maps pages around each one touched, so a photo's words
  // would otherwise keep several times what it reads resident.
  constexpr size_t kReleaseBytes = size_t{16} << 20;
  uint32_t released = 0;  // items before this one are released
  const auto release = [&](uint32_t up_to) {
    if (!a_.mapping || static_cast<size_t>(up_to - released) * kDescriptorDim < kReleaseBytes)
      return;
    a_.mapping->Release(a_.data.data() + static_cast<size_t>(released) * kDescriptorDim,
                        static_cast<size_t>(up_to - released) * kDescriptorDim);
    a_.mapping->Release(a_.object.data() + released, (up_to - released) * sizeof(int32_t));
    a_.mapping->Release(a_.row.data() + released, (up_to - released) * sizeof(uint32_t));
    released = up_to;
  };
  for (const uint32_t q : order) {
    const int leaf = query_leaves[q];
    if (leaf < 0 || leaf + 1 >= static_cast<int>(a_.leaf_start.size())) continue;
    const uint32_t begin = a_.leaf_start[leaf], end = a_.leaf_start[leaf + 1];
    if (end - begin < 2) continue;         // no second nearest to test against
    if (end - begin > crowded_) continue;  // a stop word
    const uint8_t* a = query.data() + static_cast<size_t>(q) * kDescriptorDim;
    uint32_t d1 = std::numeric_limits<uint32_t>::max(), d2 = d1;
    int best = -1;
    uint32_t best_item = 0;
    for (uint32_t item = begin; item < end; ++item) {
      const uint32_t d =
          SquaredDistance(a, a_.data.data() + static_cast<size_t>(item) * kDescriptorDim);
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = a_.object[item];
        best_item = item;
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (best >= 0 && static_cast<uint64_t>(best) < a_.num_objects && d1 < ratio2 * d2) {
      ++votes[best];
      if (matches) matches->push_back({q, best, a_.row[best_item]});
    }
    release(begin);
  }
  return votes;
}

}  // namespace defrecon
