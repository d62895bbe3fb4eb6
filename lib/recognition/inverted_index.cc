#include "recognition/inverted_index.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "util/error.h"

namespace defrecon {

WordCounts CountWords(const std::vector<int>& leaves) {
  std::vector<int> sorted = leaves;
  std::sort(sorted.begin(), sorted.end());
  WordCounts words;
  for (int leaf : sorted) {
    if (!words.empty() && words.back().first == leaf) {
      ++words.back().second;
    } else {
      words.emplace_back(leaf, 1);
    }
  }
  return words;
}

std::vector<unsigned char> SerializeLeaves(const std::vector<int>& leaves) {
  std::vector<unsigned char> out(4 + 4 * leaves.size());
  const uint32_t n = static_cast<uint32_t>(leaves.size());
  std::memcpy(out.data(), &n, 4);
  for (size_t i = 0; i < leaves.size(); ++i) {
    const int32_t leaf = leaves[i];
    std::memcpy(out.data() + 4 + 4 * i, &leaf, 4);
  }
  return out;
}

std::vector<int> DeserializeLeaves(const unsigned char* data, size_t size, const VocabTree& tree,
                                   size_t expected_count, const std::string& where) {
  const std::string field = "object_words.data";
  uint32_t n = 0;
  if (size >= 4) std::memcpy(&n, data, 4);
  if (size < 4 || size != 4 + 4 * static_cast<size_t>(n))
    Fail(where, field,
         std::to_string(size) + " bytes, not a leaf list (run 'index-vocab --rebuild')");
  if (n != expected_count)
    Fail(where, field,
         std::to_string(n) + " leaves for " + std::to_string(expected_count) +
             " descriptors (run 'index-vocab --rebuild')");
  std::vector<int> leaves(n);
  for (uint32_t i = 0; i < n; ++i) {
    int32_t node = 0;
    std::memcpy(&node, data + 4 + 4 * static_cast<size_t>(i), 4);
    if (node <= 0 || node >= tree.num_nodes() || tree.node(node).num_children != 0)
      Fail(where, field,
           "descriptor " + std::to_string(i) + ": node " + std::to_string(node) +
               " is not a leaf of the tree (run 'index-vocab --rebuild')");
    leaves[i] = node;
  }
  return leaves;
}

void InvertedIndex::AccumulateNodes(const WordCounts& words, std::vector<uint32_t>& counts,
                                    std::vector<int32_t>& touched) const {
  for (const auto& [leaf, count] : words) {
    if (leaf <= 0 || static_cast<size_t>(leaf) >= counts.size()) continue;
    for (int32_t node = leaf; node > 0; node = parents_[node]) {
      if (counts[node] == 0) touched.push_back(node);
      counts[node] += count;
    }
  }
}

namespace {

std::vector<int32_t> Parents(const VocabTree& tree) {
  std::vector<int32_t> parents(tree.num_nodes());
  for (int i = 0; i < tree.num_nodes(); ++i) parents[i] = tree.node(i).parent;
  return parents;
}

}  // namespace

InvertedIndex::InvertedIndex(const VocabTree& tree, const std::vector<WordCounts>& objects,
                             int first_level)
    : parents_(Parents(tree)) {
  const int num_nodes = tree.num_nodes();
  a_.num_objects = objects.size();

  // Per object: its node counts (sparse), objects in parallel; then M_i.
  std::vector<std::vector<std::pair<int32_t, uint32_t>>> object_nodes(objects.size());
  struct Scratch {
    std::vector<uint32_t> counts;
    std::vector<int32_t> touched;
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::parallel_for(size_t{0}, objects.size(), [&](size_t o) {
    Scratch& t = scratch.local();
    t.counts.resize(num_nodes, 0);
    t.touched.clear();
    // In the order AccumulateNodes first reaches them (a function of the object's words
    // alone), so that sums over them are the same however the index is built.
    AccumulateNodes(objects[o], t.counts, t.touched);
    object_nodes[o].reserve(t.touched.size());
    for (int32_t node : t.touched) {
      object_nodes[o].emplace_back(node, t.counts[node]);
      t.counts[node] = 0;
    }
  });
  std::vector<uint32_t> objects_at(num_nodes, 0);
  for (const auto& nodes : object_nodes)
    for (const auto& [node, count] : nodes) ++objects_at[node];
  std::vector<double> weights(num_nodes, 0.0);
  const double m = static_cast<double>(objects.size());
  std::vector<int> level(num_nodes, 0);
  for (int i = 1; i < num_nodes; ++i) level[i] = level[parents_[i]] + 1;  // parents come first
  for (int i = 1; i < num_nodes; ++i)
    if (objects_at[i] && level[i] >= first_level) weights[i] = std::log(m / objects_at[i]);

  // Inverted files of the nodes with a non-zero weight, objects in index order.
  std::vector<uint32_t> list_size(num_nodes, 0);
  for (const auto& nodes : object_nodes)
    for (const auto& [node, count] : nodes) list_size[node] += weights[node] > 0;
  std::vector<uint32_t> list_start(num_nodes + 1, 0);
  for (int i = 0; i < num_nodes; ++i) list_start[i + 1] = list_start[i] + list_size[i];
  std::vector<Entry> entries(list_start[num_nodes]);
  std::vector<uint32_t> fill(list_start.begin(), list_start.end() - 1);
  for (size_t o = 0; o < objects.size(); ++o) {
    double norm = 0;
    for (const auto& [node, count] : object_nodes[o]) norm += count * weights[node];
    if (norm <= 0) continue;
    for (const auto& [node, count] : object_nodes[o])
      if (weights[node] > 0)
        entries[fill[node]++] = {static_cast<int32_t>(o),
                                 static_cast<float>(count * weights[node] / norm)};
  }
  a_.weights = SharedArray<double>(std::move(weights));
  a_.list_start = SharedArray<uint32_t>(std::move(list_start));
  a_.entries = SharedArray<Entry>(std::move(entries));
}

InvertedIndex::InvertedIndex(const VocabTree& tree, Arrays arrays, const std::string& where)
    : parents_(Parents(tree)), a_(std::move(arrays)) {
  // The tree's own reader checked its links (parents come first, so every walk up ends at the
  // root); what is left are the lists.
  const size_t n = parents_.size();
  if (n == 0 || a_.weights.size() != n || a_.list_start.size() != n + 1)
    Fail(where, "inverted index",
         "array sizes do not match the tree's " + std::to_string(n) + " nodes (run 'index-vocab')");
  for (size_t i = 0; i < n; ++i)
    if (a_.list_start[i] > a_.list_start[i + 1] || !std::isfinite(a_.weights[i]))
      Fail(where, "inverted index",
           "node " + std::to_string(i) + " is malformed (run 'index-vocab')");
  if (a_.list_start[n] != a_.entries.size())
    Fail(where, "inverted index", "entry count does not match its lists (run 'index-vocab')");
}

std::vector<double> InvertedIndex::Score(const WordCounts& query) const {
  std::vector<double> accumulated(a_.num_objects, 0.0);
  if (parents_.empty()) return accumulated;
  std::vector<uint32_t> counts(parents_.size(), 0);
  std::vector<int32_t> touched;
  AccumulateNodes(query, counts, touched);
  double norm = 0;
  for (int32_t node : touched) norm += counts[node] * a_.weights[node];
  if (norm <= 0) return accumulated;
  for (int32_t node : touched) {
    const double q = counts[node] * a_.weights[node] / norm;
    if (q <= 0) continue;
    for (uint32_t e = a_.list_start[node]; e < a_.list_start[node + 1]; ++e) {
      const Entry& entry = a_.entries[e];
      if (static_cast<uint64_t>(entry.object) >= a_.num_objects) continue;
      const double d = entry.value;
      accumulated[entry.object] += std::abs(q - d) - q - d;
    }
  }
  // 1 - (2 + acc) / 2
  for (double& s : accumulated) s = -0.5 * s;
  return accumulated;
}

Eigen::VectorXd InvertedIndex::DenseVector(const WordCounts& words) const {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(parents_.size()));
  for (const auto& [leaf, count] : words)
    for (int32_t node = leaf; node > 0; node = parents_[node]) v[node] += count * a_.weights[node];
  const double norm = v.lpNorm<1>();
  if (norm > 0) v /= norm;
  return v;
}

}  // namespace defrecon
