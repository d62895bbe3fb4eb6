#include "recognition/inverted_index.h"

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

std::vector<unsigned char> SerializeWords(const WordCounts& words) {
  std::vector<unsigned char> out(4 + 8 * words.size());
  const uint32_t n = static_cast<uint32_t>(words.size());
  std::memcpy(out.data(), &n, 4);
  for (size_t i = 0; i < words.size(); ++i) {
    std::memcpy(out.data() + 4 + 8 * i, &words[i].first, 4);
    std::memcpy(out.data() + 8 + 8 * i, &words[i].second, 4);
  }
  return out;
}

WordCounts DeserializeWords(const std::vector<unsigned char>& blob, const VocabTree& tree,
                            const std::string& where) {
  uint32_t n = 0;
  if (blob.size() >= 4) std::memcpy(&n, blob.data(), 4);
  if (blob.size() < 4 || blob.size() != 4 + 8 * static_cast<size_t>(n))
    Fail(where, "object_words.data",
         std::to_string(blob.size()) + " bytes, not a word list (run 'index-vocab --rebuild')");
  WordCounts words(n);
  for (uint32_t i = 0; i < n; ++i) {
    std::memcpy(&words[i].first, blob.data() + 4 + 8 * i, 4);
    std::memcpy(&words[i].second, blob.data() + 8 + 8 * i, 4);
    const int32_t node = words[i].first;
    if (node <= 0 || node >= tree.num_nodes() || tree.node(node).num_children != 0 ||
        (i > 0 && node <= words[i - 1].first))
      Fail(where, "object_words.data",
           "word " + std::to_string(i) +
               " is not a leaf of the tree in increasing order (run "
               "'index-vocab --rebuild')");
  }
  return words;
}

void InvertedIndex::AccumulateNodes(const WordCounts& words, std::vector<uint32_t>& counts,
                                    std::vector<int32_t>& touched) const {
  for (const auto& [leaf, count] : words) {
    for (int32_t node = leaf; node > 0; node = parents_[node]) {
      if (counts[node] == 0) touched.push_back(node);
      counts[node] += count;
    }
  }
}

InvertedIndex::InvertedIndex(const VocabTree& tree, const std::vector<WordCounts>& objects,
                             int first_level)
    : num_objects_(objects.size()) {
  const int num_nodes = tree.num_nodes();
  parents_.resize(num_nodes);
  for (int i = 0; i < num_nodes; ++i) parents_[i] = tree.node(i).parent;

  // Per object: its node counts (sparse), and M_i over objects.
  std::vector<std::vector<std::pair<int32_t, uint32_t>>> object_nodes(objects.size());
  std::vector<uint32_t> objects_at(num_nodes, 0);
  std::vector<uint32_t> counts(num_nodes, 0);
  std::vector<int32_t> touched;
  for (size_t o = 0; o < objects.size(); ++o) {
    touched.clear();
    AccumulateNodes(objects[o], counts, touched);
    std::sort(touched.begin(), touched.end());
    for (int32_t node : touched) {
      object_nodes[o].emplace_back(node, counts[node]);
      ++objects_at[node];
      counts[node] = 0;
    }
  }
  weights_.assign(num_nodes, 0.0);
  const double m = static_cast<double>(objects.size());
  std::vector<int> level(num_nodes, 0);
  for (int i = 1; i < num_nodes; ++i) level[i] = level[parents_[i]] + 1;  // parents come first
  for (int i = 1; i < num_nodes; ++i)
    if (objects_at[i] && level[i] >= first_level) weights_[i] = std::log(m / objects_at[i]);

  // Inverted files of the nodes with a non-zero weight, objects in index order.
  std::vector<uint32_t> list_size(num_nodes, 0);
  for (const auto& nodes : object_nodes)
    for (const auto& [node, count] : nodes) list_size[node] += weights_[node] > 0;
  list_start_.assign(num_nodes + 1, 0);
  for (int i = 0; i < num_nodes; ++i) list_start_[i + 1] = list_start_[i] + list_size[i];
  entries_.resize(list_start_[num_nodes]);
  std::vector<uint32_t> fill(list_start_.begin(), list_start_.end() - 1);
  for (size_t o = 0; o < objects.size(); ++o) {
    double norm = 0;
    for (const auto& [node, count] : object_nodes[o]) norm += count * weights_[node];
    if (norm <= 0) continue;
    for (const auto& [node, count] : object_nodes[o])
      if (weights_[node] > 0)
        entries_[fill[node]++] = {static_cast<int32_t>(o),
                                  static_cast<float>(count * weights_[node] / norm)};
  }
}

std::vector<double> InvertedIndex::Score(const WordCounts& query) const {
  std::vector<double> accumulated(num_objects_, 0.0);
  if (parents_.empty()) return accumulated;
  std::vector<uint32_t> counts(parents_.size(), 0);
  std::vector<int32_t> touched;
  AccumulateNodes(query, counts, touched);
  double norm = 0;
  for (int32_t node : touched) norm += counts[node] * weights_[node];
  if (norm <= 0) return accumulated;
  for (int32_t node : touched) {
    const double q = counts[node] * weights_[node] / norm;
    if (q <= 0) continue;
    for (uint32_t e = list_start_[node]; e < list_start_[node + 1]; ++e) {
      const double d = entries_[e].value;
      accumulated[entries_[e].object] += std::abs(q - d) - q - d;
    }
  }
  // 1 - (2 + acc) / 2
  for (double& s : accumulated) s = -0.5 * s;
  return accumulated;
}

Eigen::VectorXd InvertedIndex::DenseVector(const WordCounts& words) const {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(parents_.size()));
  for (const auto& [leaf, count] : words)
    for (int32_t node = leaf; node > 0; node = parents_[node]) v[node] += count * weights_[node];
  const double norm = v.lpNorm<1>();
  if (norm > 0) v /= norm;
  return v;
}

}  // namespace defrecon
