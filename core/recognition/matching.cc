#include "core/recognition/matching.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace afford {
namespace {

// The L1 distance of two histograms of `n` bins, in eight partial sums so that the compiler can
// vectorise the loop (one running sum is a dependency chain it may not reorder): matching
// scans the catalogue. Given up, with a result above `bound`, once the sum so far and
// `rest[b]` (a lower bound of the distance over the bins from block b on, b = i / kPooledBins)
// pass `bound`; otherwise exact, and the same float operations in the same order whatever
// the bound.
double BoundedL1(const float* a, const float* b, size_t n, const float* rest, double bound) {
  constexpr size_t kCheckEvery = 8 * kPooledBins;  // bins between checks of the bound
  static_assert(kPooledBins == 8, "the partial sums are one pooled block wide");
  float partial[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) partial[j] += std::abs(a[i + j] - b[i + j]);
    if ((i + 8) % kCheckEvery == 0 && i + 8 < n) {
      float so_far = 0;
      for (float p : partial) so_far += p;
      if (so_far + rest[(i + 8) / kPooledBins] > bound)
        return std::numeric_limits<double>::infinity();
    }
  }
  double d = 0;
  for (; i < n; ++i) d += std::abs(a[i] - b[i]);
  for (float p : partial) d += p;
  return d;
}

// The pooled lower bound of two histograms' L1 distance, in four partial sums (vectorised).
float PooledDistance(const float* a, const float* b, size_t blocks) {
  float partial[4] = {0, 0, 0, 0};
  size_t i = 0;
  for (; i + 4 <= blocks; i += 4) {
    for (int j = 0; j < 4; ++j) partial[j] += std::abs(a[i + j] - b[i + j]);
  }
  for (; i < blocks; ++i) partial[0] += std::abs(a[i] - b[i]);
  return partial[0] + partial[1] + partial[2] + partial[3];
}

}  // namespace

// The catalogue is read model by model, so a model's nearest view is known when its last view
// has been compared; the listed models so far then set the bound for the next ones. The skips
// must never drop a signature that counts: the pooled sums are float sums in another order
// than the distance's, so the bound is widened by more than their rounding.
std::vector<SignatureMatches> MatchSignatures(const std::vector<const ViewSignature*>& mine,
                                              const std::vector<RecognitionModel>& models, int kind,
                                              size_t k, size_t models_listed,
                                              double model_distance_ratio) {
  auto nearer = [](const Neighbour& a, const Neighbour& b) { return a.distance < b.distance; };
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  if (models_listed == 0) model_distance_ratio = 0;  // no model listed: only the k nearest count
  struct Query {
    std::vector<float> pooled;
    std::vector<Neighbour> heap;                // max-heap of the k nearest so far
    std::vector<Neighbour> listed;              // the nearest models so far, nearest first
    Neighbour of_model{-1, -1, -1, kInfinity};  // the current model's nearest so far
    double nearest = kInfinity;
  };
  std::vector<Query> queries(mine.size());
  size_t most_blocks = 0;
  for (size_t s = 0; s < mine.size(); ++s) {
    queries[s].pooled = PoolHistogram(mine[s]->histogram);
    most_blocks = std::max(most_blocks, queries[s].pooled.size());
  }
  auto list_model = [&](Query& q) {
    if (q.of_model.model < 0 || models_listed == 0) return;
    if (q.listed.size() < models_listed || q.of_model.distance < q.listed.back().distance) {
      if (q.listed.size() == models_listed) q.listed.pop_back();
      q.listed.insert(std::upper_bound(q.listed.begin(), q.listed.end(), q.of_model, nearer),
                      q.of_model);
    }
    q.of_model = {-1, -1, -1, kInfinity};
  };
  std::vector<float> rest(most_blocks + 1);
  PooledSignatures made_here;
  for (size_t m = 0; m < models.size(); ++m) {
    const ModelViews& model = *models[m].views;
    const PooledSignatures* index = &model.pooled[kind];
    if (!IndexesSignatures(*index, model, kind)) {  // a model built without IndexModelViews
      made_here = PoolSignatures(model, kind);
      index = &made_here;
    }
    for (size_t row = 0; row < index->owners.size(); ++row) {
      const float* pooled = index->rows.data() + row * index->blocks;
      const std::vector<float>* theirs = nullptr;  // read only when the pooled rows do not decide
      for (size_t s = 0; s < mine.size(); ++s) {
        Query& q = queries[s];
        const std::vector<float>& a = mine[s]->histogram;
        // What could still count: entering the k nearest, or being this model's nearest and
        // among the listed models, within the ratio of the nearest of all.
        const double for_heap = q.heap.size() < k ? kInfinity : q.heap.front().distance;
        double for_model = std::min(q.of_model.distance, model_distance_ratio * q.nearest);
        if (!q.listed.empty() && q.listed.size() >= models_listed) {
          for_model = std::min(for_model, q.listed.back().distance);
        }
        const double bound = std::max(for_heap, for_model) * (1 + 1e-5) + 1e-5;
        // Pooled rows are comparable when the histograms have the same size.
        const size_t blocks = a.size() == index->bins ? index->blocks : 0;
        if (blocks > 0 && PooledDistance(q.pooled.data(), pooled, blocks) > bound) continue;
        if (theirs == nullptr) {
          theirs = &model.views[index->owners[row].first]
                        .signatures[kind][index->owners[row].second]
                        .histogram;
        }
        const size_t n = std::min(a.size(), theirs->size());
        if (blocks == 0) std::fill(rest.begin(), rest.end(), 0.0f);  // no bound from the rows
        rest[blocks] = 0.0f;
        for (size_t b = blocks; b-- > 0;) rest[b] = rest[b + 1] + std::abs(q.pooled[b] - pooled[b]);
        const double distance = BoundedL1(a.data(), theirs->data(), n, rest.data(), bound);
        if (distance > bound) continue;
        const Neighbour found{static_cast<int>(m), static_cast<int>(index->owners[row].first),
                              static_cast<int>(index->owners[row].second), distance};
        if (found.distance < q.of_model.distance) q.of_model = found;
        q.nearest = std::min(q.nearest, found.distance);
        if (q.heap.size() < k) {
          q.heap.push_back(found);
          std::push_heap(q.heap.begin(), q.heap.end(), nearer);
        } else if (found.distance < q.heap.front().distance) {
          std::pop_heap(q.heap.begin(), q.heap.end(), nearer);
          q.heap.back() = found;
          std::push_heap(q.heap.begin(), q.heap.end(), nearer);
        }
      }
    }
    for (Query& q : queries) list_model(q);
  }
  std::vector<SignatureMatches> out(mine.size());
  for (size_t s = 0; s < mine.size(); ++s) {
    Query& q = queries[s];
    out[s].nearest = std::move(q.heap);
    std::sort_heap(out[s].nearest.begin(), out[s].nearest.end(), nearer);
    const double nearest = out[s].nearest.empty() ? kInfinity : out[s].nearest[0].distance;
    for (const Neighbour& n : q.listed) {
      if (n.distance <= model_distance_ratio * nearest) out[s].nearest_of_model.push_back(n);
    }
  }
  return out;
}

}  // namespace afford
