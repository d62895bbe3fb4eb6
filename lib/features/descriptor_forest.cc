#include "features/descriptor_forest.h"

#include <algorithm>
#include <array>
#include <numeric>

#include "features/descriptor_distance.h"
#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {
namespace {

// splitmix64: a fixed, portable sequence (std distributions differ between libraries).
uint64_t NextRandom(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

constexpr int kSplitCandidates = 5;  // FLANN's RAND_DIM

}  // namespace

void ForestOptions::Check() const {
  CheckAtLeast("ForestOptions", "trees", trees, 1);
  CheckAtLeast("ForestOptions", "leaf_size", leaf_size, 1);
}

DescriptorForest::DescriptorForest(const Descriptors& data, const ForestOptions& options)
    : options_(options), size_(static_cast<size_t>(data.rows())) {
  options.Check();
  trees_.resize(static_cast<size_t>(options.trees));
  for (int t = 0; t < options.trees; ++t) {
    Tree& tree = trees_[static_cast<size_t>(t)];
    tree.ids.resize(size_);
    std::iota(tree.ids.begin(), tree.ids.end(), 0);
    uint64_t rng = options.seed + static_cast<uint64_t>(t) * 0x632be59bd9b4e019ULL;
    if (size_ > 0) Build(tree, data, 0, static_cast<int>(size_), rng);
    tree.data.resize(size_ * kDescriptorDim);
    for (size_t i = 0; i < size_; ++i)
      std::copy_n(data.row(tree.ids[i]).data(), kDescriptorDim, &tree.data[i * kDescriptorDim]);
  }
}

int32_t DescriptorForest::Build(Tree& tree, const Descriptors& data, int begin, int end,
                                uint64_t& rng) {
  const int32_t index = static_cast<int32_t>(tree.nodes.size());
  tree.nodes.emplace_back();
  const int count = end - begin;
  std::array<double, kDescriptorDim> mean{}, var{};
  if (count > options_.leaf_size) {
    for (int i = begin; i < end; ++i) {
      const uint8_t* row = data.row(tree.ids[i]).data();
      for (int c = 0; c < kDescriptorDim; ++c) mean[c] += row[c];
    }
    for (double& m : mean) m /= count;
    for (int i = begin; i < end; ++i) {
      const uint8_t* row = data.row(tree.ids[i]).data();
      for (int c = 0; c < kDescriptorDim; ++c) var[c] += (row[c] - mean[c]) * (row[c] - mean[c]);
    }
  }
  // Candidates: the highest-variance dimensions that vary at all (identical rows stay a leaf).
  std::array<int, kDescriptorDim> dims;
  std::iota(dims.begin(), dims.end(), 0);
  const int k = std::min(kSplitCandidates, kDescriptorDim);
  std::partial_sort(dims.begin(), dims.begin() + k, dims.end(),
                    [&](int x, int y) { return var[x] > var[y] || (var[x] == var[y] && x < y); });
  int usable = 0;
  while (usable < k && var[dims[usable]] > 0) ++usable;
  if (count <= options_.leaf_size || usable == 0) {
    tree.nodes[index] = {-1, 0, begin, end};
    min_leaf_ = std::min(min_leaf_, count);
    return index;
  }
  const int dim = dims[NextRandom(rng) % static_cast<uint64_t>(usable)];
  // Split at the median (FLANN: the mean) so leaves hold between half and all of leaf_size:
  // the search can then bound how many more leaves it will open (see Search).
  const int m = begin + count / 2;
  std::nth_element(tree.ids.begin() + begin, tree.ids.begin() + m, tree.ids.begin() + end,
                   [&](int32_t x, int32_t y) { return data(x, dim) < data(y, dim); });
  const float split = static_cast<float>(data(tree.ids[m], dim));
  const int32_t left = Build(tree, data, begin, m, rng);
  const int32_t right = Build(tree, data, m, end, rng);
  tree.nodes[index] = {dim, split, left, right};
  return index;
}

[[gnu::always_inline]] inline void DescriptorForest::Descend(int tree_index, int32_t node,
                                                             float bound, const uint8_t* q,
                                                             int checks, std::vector<Branch>& queue,
                                                             Nearest2& best, int& checked) const {
  const Tree& tree = trees_[static_cast<size_t>(tree_index)];
  for (;;) {
    const Node& n = tree.nodes[static_cast<size_t>(node)];
    if (n.dim < 0) break;
    const float diff = static_cast<float>(q[n.dim]) - n.split;
    const int32_t near = diff < 0 ? n.a : n.b, far = diff < 0 ? n.b : n.a;
    // FLANN's incremental bound: the squared distance to each plane crossed, summed.
    const float far_bound = bound + diff * diff;
    if (far_bound < static_cast<float>(best.second_distance)) {
      // Kept in descending order, the next branch last. A branch with more better ones
      // queued than leaves left to open can never be opened: the queue is cut to that many.
      const size_t keep = static_cast<size_t>((checks - checked) / min_leaf_ + 1);
      auto at = queue.end();
      while (at != queue.begin() && (at - 1)->bound < far_bound) --at;
      const size_t better = static_cast<size_t>(queue.end() - at);
      if (better < keep) {
        queue.insert(at, {far_bound, tree_index, far});
        if (queue.size() > keep) queue.erase(queue.begin(), queue.end() - keep);
      }
    }
    node = near;
  }
  const Node& leaf = tree.nodes[static_cast<size_t>(node)];
  for (int32_t i = leaf.a; i < leaf.b; ++i) {
    const int32_t id = tree.ids[static_cast<size_t>(i)];
    const uint32_t d = SquaredDistance(q, &tree.data[static_cast<size_t>(i) * kDescriptorDim]);
    if (d >= best.second_distance || id == best.first || id == best.second) continue;
    if (d < best.first_distance) {
      best.second = best.first;
      best.second_distance = best.first_distance;
      best.first = id;
      best.first_distance = d;
    } else {
      best.second = id;
      best.second_distance = d;
    }
  }
  checked += leaf.b - leaf.a;
}

// Cloned for AVX2 and the x86-64 baseline, chosen when the program loads: distances are most
// of a search and AVX2 compares 16 bytes a step with one instruction.
[[gnu::target_clones("avx2", "default")]] std::vector<Nearest2> DescriptorForest::Search(
    const Descriptors& queries, int checks) const {
  std::vector<Nearest2> result(static_cast<size_t>(queries.rows()));
  if (size_ == 0) return result;
  std::vector<Branch> queue;
  for (Eigen::Index r = 0; r < queries.rows(); ++r) {
    const uint8_t* q = queries.row(r).data();
    Nearest2& best = result[static_cast<size_t>(r)];
    queue.clear();
    int checked = 0;
    for (int t = 0; t < options_.trees; ++t) Descend(t, 0, 0, q, checks, queue, best, checked);
    while (checked < checks && !queue.empty()) {
      const Branch b = queue.back();
      queue.pop_back();
      if (b.bound >= static_cast<float>(best.second_distance)) break;
      Descend(b.tree, b.node, b.bound, q, checks, queue, best, checked);
    }
  }
  return result;
}

}  // namespace defrecon
