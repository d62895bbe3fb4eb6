#include "recognition/vocab_tree.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {
namespace {

using RowVector = Eigen::Matrix<float, 1, kDescriptorDim>;
using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, kDescriptorDim, Eigen::RowMajor>;

// SplitMix64: decorrelates the per-node seeds derived from (seed, node).
uint64_t MixSeed(uint64_t seed, uint64_t node) {
  uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (node + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// A uniform double in [0, 1) from the generator's bits, identical on every platform
// (std::uniform_real_distribution is not specified bit for bit).
double Uniform(std::mt19937_64& rng) { return (rng() >> 11) * 0x1.0p-53; }

float SquaredDistance(const float* a, const float* b) {
  float sum = 0;
  for (int d = 0; d < kDescriptorDim; ++d) {
    const float diff = a[d] - b[d];
    sum += diff * diff;
  }
  return sum;
}

// Nearest of `centres` rows to `x` (ties: the lower index).
int Nearest(const FloatRows& centres, const float* x) {
  int best = 0;
  float best_d = std::numeric_limits<float>::max();
  for (int c = 0; c < centres.rows(); ++c) {
    const float d = SquaredDistance(centres.row(c).data(), x);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

// k-means with k-means++ seeding on the rows `members` of `data`. Returns the centres of the
// non-empty clusters and each member's cluster. Deterministic: assignments are per point and
// sums run in member order.
FloatRows KMeans(const FloatRows& data, const std::vector<int>& members, int k, int iterations,
                 uint64_t seed, std::vector<int>* assignment) {
  const size_t n = members.size();
  std::mt19937_64 rng(seed);
  FloatRows centres(k, kDescriptorDim);
  // k-means++ (Arthur & Vassilvitskii 2007): each next centre drawn with probability
  // proportional to the squared distance to the nearest centre so far.
  std::vector<double> nearest(n, std::numeric_limits<double>::max());
  int chosen = 0;
  size_t pick = static_cast<size_t>(Uniform(rng) * n);
  while (chosen < k) {
    centres.row(chosen) = data.row(members[pick]);
    const float* c = centres.row(chosen).data();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const auto& r) {
      for (size_t i = r.begin(); i != r.end(); ++i)
        nearest[i] = std::min<double>(nearest[i], SquaredDistance(data.row(members[i]).data(), c));
    });
    ++chosen;
    if (chosen == k) break;
    double total = 0;
    for (double d : nearest) total += d;
    if (total <= 0) break;  // fewer distinct points than k
    double target = Uniform(rng) * total;
    pick = n - 1;
    for (size_t i = 0; i < n; ++i) {
      target -= nearest[i];
      if (target < 0) {
        pick = i;
        break;
      }
    }
  }
  centres.conservativeResize(chosen, Eigen::NoChange);

  std::vector<int>& a = *assignment;
  a.assign(n, -1);
  for (int it = 0; it <= iterations; ++it) {
    std::vector<char> changed(n, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), [&](const auto& r) {
      for (size_t i = r.begin(); i != r.end(); ++i) {
        const int c = Nearest(centres, data.row(members[i]).data());
        changed[i] = c != a[i];
        a[i] = c;
      }
    });
    bool any = false;
    for (char c : changed) any = any || c;
    if (!any || it == iterations) break;
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(centres.rows(), kDescriptorDim);
    std::vector<int> counts(centres.rows(), 0);
    for (size_t i = 0; i < n; ++i) {
      sums.row(a[i]) += data.row(members[i]).cast<double>();
      ++counts[a[i]];
    }
    for (int c = 0; c < centres.rows(); ++c)
      if (counts[c]) centres.row(c) = (sums.row(c) / counts[c]).cast<float>();
  }
  // Drop empty clusters, renumbering the assignment.
  std::vector<int> counts(centres.rows(), 0), renumber(centres.rows(), -1);
  for (int c : a) ++counts[c];
  FloatRows kept(centres.rows(), kDescriptorDim);
  int m = 0;
  for (int c = 0; c < centres.rows(); ++c) {
    if (!counts[c]) continue;
    renumber[c] = m;
    kept.row(m++) = centres.row(c);
  }
  kept.conservativeResize(m, Eigen::NoChange);
  for (int& c : a) c = renumber[c];
  return kept;
}

void AppendBytes(std::vector<unsigned char>& out, const void* data, size_t bytes) {
  const size_t at = out.size();
  out.resize(at + bytes);
  if (bytes) std::memcpy(out.data() + at, data, bytes);
}

template <typename T>
void Append(std::vector<unsigned char>& out, const T& value) {
  AppendBytes(out, &value, sizeof(T));
}

}  // namespace

int DefaultDepth(size_t num_descriptors, int branching) {
  const double leaves = std::max(1.0, num_descriptors / 10.0);
  return std::max(1, static_cast<int>(std::lround(std::log(leaves) / std::log(branching))));
}

int DefaultDepth(size_t training, size_t total, int branching) {
  int depth = DefaultDepth(training, branching);
  double leaves = std::pow(static_cast<double>(branching), depth);
  while (static_cast<double>(total) / leaves > kMaxMeanLeafItems) {
    ++depth;
    leaves *= branching;
  }
  return depth;
}

void VocabTreeParams::Check() const {
  CheckAtLeast("VocabTreeParams", "branching", branching, 2);
  CheckAtLeast("VocabTreeParams", "depth", depth, 0);
  CheckAtLeast("VocabTreeParams", "iterations", iterations, 1);
}

VocabTree VocabTree::Train(const Descriptors& training, const VocabTreeParams& params) {
  params.Check();
  if (training.rows() == 0) Fail("vocabulary tree", "training", "no descriptors to train on");
  VocabTree tree;
  tree.branching_ = params.branching;
  tree.depth_ = params.depth > 0 ? params.depth : DefaultDepth(training.rows(), params.branching);
  const FloatRows data = training.cast<float>();
  tree.nodes_.push_back(Node{});
  std::vector<RowVector> centres = {RowVector::Zero()};

  struct Pending {
    int node;
    std::vector<int> members;
  };
  std::vector<Pending> frontier(1);
  frontier[0].node = 0;
  frontier[0].members.resize(training.rows());
  for (int i = 0; i < training.rows(); ++i) frontier[0].members[i] = i;

  for (int level = 0; level < tree.depth_ && !frontier.empty(); ++level) {
    // Cluster every node of this level independently, then number the children in frontier
    // order, so ids do not depend on scheduling.
    std::vector<FloatRows> child_centres(frontier.size());
    std::vector<std::vector<int>> assignment(frontier.size());
    tbb::parallel_for(size_t{0}, frontier.size(), [&](size_t f) {
      const Pending& p = frontier[f];
      if (p.members.size() <= static_cast<size_t>(params.branching)) return;  // stays a leaf
      child_centres[f] = KMeans(data, p.members, params.branching, params.iterations,
                                MixSeed(params.seed, p.node), &assignment[f]);
    });
    std::vector<Pending> next;
    for (size_t f = 0; f < frontier.size(); ++f) {
      const int k = static_cast<int>(child_centres[f].rows());
      if (k < 2) continue;  // not split: all points alike
      Node& parent = tree.nodes_[frontier[f].node];
      parent.first_child = static_cast<int32_t>(tree.nodes_.size());
      parent.num_children = k;
      const size_t first_next = next.size();
      for (int c = 0; c < k; ++c) {
        Node child;
        child.parent = frontier[f].node;
        next.push_back(Pending{static_cast<int>(tree.nodes_.size()), {}});
        tree.nodes_.push_back(child);
        centres.push_back(child_centres[f].row(c));
      }
      const std::vector<int>& members = frontier[f].members;
      for (size_t i = 0; i < members.size(); ++i)
        next[first_next + assignment[f][i]].members.push_back(members[i]);
    }
    frontier = std::move(next);
  }
  tree.centres_.resize(static_cast<Eigen::Index>(centres.size()), kDescriptorDim);
  for (size_t i = 0; i < centres.size(); ++i) tree.centres_.row(i) = centres[i];
  return tree;
}

int VocabTree::NumLeaves() const {
  int leaves = 0;
  for (const Node& n : nodes_) leaves += n.num_children == 0;
  return leaves;
}

int VocabTree::Quantize(const uint8_t* descriptor) const {
  RowVector x;
  for (int d = 0; d < kDescriptorDim; ++d) x[d] = descriptor[d];
  int id = 0;
  while (nodes_[id].num_children) {
    const Node& n = nodes_[id];
    // Squared distances as differences (not |c|^2 - 2 c.x, which loses float precision).
    int best = n.first_child;
    float best_score = std::numeric_limits<float>::max();
    for (int c = n.first_child; c < n.first_child + n.num_children; ++c) {
      const float score = (Eigen::Map<const RowVector>(centres_.row(c).data()) - x).squaredNorm();
      if (score < best_score) {
        best_score = score;
        best = c;
      }
    }
    id = best;
  }
  return id;
}

std::vector<int> VocabTree::Quantize(const Descriptors& descriptors) const {
  std::vector<int> words(descriptors.rows());
  for (Eigen::Index i = 0; i < descriptors.rows(); ++i)
    words[i] = Quantize(descriptors.row(i).data());
  return words;
}

std::vector<unsigned char> VocabTree::Serialize() const {
  std::vector<unsigned char> out;
  out.reserve(20 + nodes_.size() * (12 + 4 * kDescriptorDim));
  AppendBytes(out, "DRVOCAB", 8);  // with its terminating NUL
  Append(out, static_cast<int32_t>(branching_));
  Append(out, static_cast<int32_t>(depth_));
  Append(out, static_cast<int32_t>(nodes_.size()));
  for (const Node& n : nodes_) {
    Append(out, n.parent);
    Append(out, n.first_child);
    Append(out, n.num_children);
  }
  AppendBytes(out, centres_.data(), centres_.size() * sizeof(float));
  return out;
}

VocabTree VocabTree::Deserialize(const std::vector<unsigned char>& blob, const std::string& where) {
  return Deserialize(blob.data(), blob.size(), where);
}

VocabTree VocabTree::Deserialize(const unsigned char* data, size_t size, const std::string& where) {
  const std::string field = "vocab_tree.data";
  if (size < 20 || std::memcmp(data, "DRVOCAB", 8) != 0)
    Fail(where, field, "not a vocabulary tree blob (run 'index-vocab --rebuild')");
  int32_t header[3];
  std::memcpy(header, data + 8, sizeof(header));
  VocabTree tree;
  tree.branching_ = header[0];
  tree.depth_ = header[1];
  const int64_t count = header[2];
  const size_t expected = 20 + static_cast<size_t>(count) * (12 + 4 * kDescriptorDim);
  if (count < 1 || size != expected)
    Fail(where, field,
         std::to_string(size) + " bytes, expected " + std::to_string(expected) + " for " +
             std::to_string(count) + " nodes");
  tree.nodes_.resize(count);
  std::memcpy(static_cast<void*>(tree.nodes_.data()), data + 20, count * 12);
  for (int64_t i = 0; i < count; ++i) {
    const Node& n = tree.nodes_[i];
    if (n.num_children < 0 ||
        (n.num_children &&
         (n.first_child <= i || int64_t{n.first_child} + n.num_children > count)) ||
        (i > 0 && (n.parent < 0 || n.parent >= i)))
      Fail(where, field, "node " + std::to_string(i) + " has out-of-range links");
  }
  tree.centres_.resize(count, kDescriptorDim);
  std::memcpy(tree.centres_.data(), data + 20 + count * 12, count * kDescriptorDim * sizeof(float));
  return tree;
}

}  // namespace defrecon
