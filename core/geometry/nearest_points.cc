#include "core/geometry/nearest_points.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nanoflann.hpp>
#include <numeric>

namespace afford {

// nanoflann reads the points through this adaptor.
struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                                 PointsAdaptor, 3, uint32_t>;

// The nearest point within sqrt(max_sq): the search starts with that bound and so skips every
// cell beyond it (nanoflann's KNNResultSet starts unbounded).
struct NearestWithin {
  float distance_sq;
  int index = -1;
  void init() {}
  size_t size() const { return index >= 0 ? 1 : 0; }
  bool full() const { return true; }
  bool addPoint(float d, uint32_t i) {
    if (d <= distance_sq) {
      distance_sq = d;
      index = static_cast<int>(i);
    }
    return true;
  }
  float worstDist() const { return distance_sq; }
};

// Any point within sqrt(max_sq): the first one found stops the search (false from addPoint).
struct FirstWithin {
  float max_sq;
  bool found = false;
  void init() {}
  size_t size() const { return found ? 1 : 0; }
  bool full() const { return true; }
  bool addPoint(float, uint32_t) {
    found = true;  // nanoflann offers only points nearer than worstDist()
    return false;
  }
  float worstDist() const { return max_sq; }
};

// The kFew nearest within sqrt(max_sq), nearest first (AlignIcp reuses them).
struct FewNearestWithin {
  static constexpr int kFew = NearestPoints::kFew;
  float sqs[kFew];
  uint32_t indices[kFew];
  int count = 0;
  explicit FewNearestWithin(float max_sq) { std::fill(sqs, sqs + kFew, max_sq); }
  void init() {}
  size_t size() const { return static_cast<size_t>(count); }
  bool full() const { return true; }
  bool addPoint(float d, uint32_t index) {
    if (!(d < sqs[kFew - 1])) return true;
    int at = std::min(count, kFew - 1);
    for (; at > 0 && sqs[at - 1] > d; --at) {
      sqs[at] = sqs[at - 1];
      indices[at] = indices[at - 1];
    }
    sqs[at] = d;
    indices[at] = index;
    count = std::min(count + 1, kFew);
    return true;
  }
  float worstDist() const { return sqs[kFew - 1]; }
};

// nanoflann's radius search writes (index, distance) pairs into a fresh vector per query;
// this result set appends the indices straight to the caller's reused one.
struct IndicesWithin {
  float radius_sq;
  std::vector<int>& indices;
  void init() {}
  void clear() { indices.clear(); }
  size_t size() const { return indices.size(); }
  bool full() const { return true; }
  bool addPoint(float distance_sq, uint32_t index) {
    if (distance_sq < radius_sq) indices.push_back(static_cast<int>(index));
    return true;
  }
  float worstDist() const { return radius_sq; }
};

struct NearestPoints::Index {
  PointsAdaptor adaptor;
  Tree tree;
  explicit Index(const std::vector<Eigen::Vector3f>* points)
      : adaptor{points}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {}
};

NearestPoints::NearestPoints(std::vector<Eigen::Vector3f> points) : points_(std::move(points)) {
  if (!points_.empty()) index_ = std::make_unique<Index>(&points_);
}

NearestPoints::~NearestPoints() = default;

int NearestPoints::Nearest(const Eigen::Vector3f& query, float max_sq, float* sq) const {
  if (!index_) return -1;
  NearestWithin result{max_sq};
  index_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (result.index < 0) return -1;
  if (sq != nullptr) *sq = result.distance_sq;
  return result.index;
}

bool NearestPoints::AnyWithin(const Eigen::Vector3f& query, float max_sq) const {
  if (!index_) return false;
  FirstWithin result{max_sq};
  index_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  return result.found;
}

int NearestPoints::NearestFew(const Eigen::Vector3f& query, float max_sq, int* indices, float* sqs,
                              float* beyond_sq) const {
  *beyond_sq = max_sq;
  if (!index_) return 0;
  FewNearestWithin result(max_sq);
  index_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  for (int i = 0; i < result.count; ++i) {
    indices[i] = static_cast<int>(result.indices[i]);
    sqs[i] = result.sqs[i];
  }
  *beyond_sq = result.sqs[kFew - 1];
  return result.count;
}

void NearestPoints::WithinRadius(const Eigen::Vector3f& query, float radius_sq,
                                 std::vector<int>& out) const {
  out.clear();
  if (!index_) return;
  IndicesWithin result{radius_sq, out};
  index_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams(32, 0, false));
}

namespace {

// The squared distance as nanoflann's L2_Simple_Adaptor sums it (x, then y, then z), so that a
// pair is within a radius here exactly when the k-d tree's radius query says so.
float SquaredDistance(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  float sum = 0;
  for (int d = 0; d < 3; ++d) {
    const float diff = a[d] - b[d];
    sum += diff * diff;
  }
  return sum;
}

// Calls pair(i, j) once for every two points closer than sqrt(radius_sq), on a grid of
// radius-sized cells where each two neighbouring cells are compared once.
template <class Pair>
void ForEachPairWithin(const std::vector<Eigen::Vector3f>& points, float radius_sq, Pair&& pair) {
  const size_t n = points.size();
  if (n == 0) return;
  // Every neighbour lies in the point's cell or one of the 26 around it. Keys order the cells
  // by z, then y, then x.
  constexpr int64_t kSpan = int64_t{1} << 20;  // cells per axis
  Eigen::Vector3f low = points[0], high = points[0];
  for (const Eigen::Vector3f& p : points) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  // Larger cells only when the points spread over more than kSpan radii (or the radius is 0).
  const float cell = std::max({std::sqrt(radius_sq), (high - low).maxCoeff() / (kSpan - 4),
                               std::numeric_limits<float>::min()});
  auto key_of = [&](int64_t x, int64_t y, int64_t z) { return (z * kSpan + y) * kSpan + x; };
  auto coordinate = [&](const Eigen::Vector3f& p, int d) {
    return static_cast<int64_t>(std::floor((p[d] - low[d]) / cell)) + 1;  // from 1: x - 1 >= 0
  };
  std::vector<std::pair<int64_t, int>> keyed(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = points[i];
    keyed[i] = {key_of(coordinate(p, 0), coordinate(p, 1), coordinate(p, 2)), static_cast<int>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<int64_t> cell_keys;
  std::vector<size_t> cell_begin;  // into keyed
  for (size_t i = 0; i < n; ++i) {
    if (i == 0 || keyed[i].first != keyed[i - 1].first) {
      cell_keys.push_back(keyed[i].first);
      cell_begin.push_back(i);
    }
  }
  cell_begin.push_back(n);
  auto compare = [&](size_t a_begin, size_t a_end, size_t b_begin, size_t b_end, bool same) {
    for (size_t a = a_begin; a < a_end; ++a) {
      const int i = keyed[a].second;
      for (size_t b = same ? a + 1 : b_begin; b < b_end; ++b) {
        const int j = keyed[b].second;
        if (SquaredDistance(points[i], points[j]) < radius_sq) pair(i, j);
      }
    }
  };
  for (size_t c = 0; c < cell_keys.size(); ++c) {
    compare(cell_begin[c], cell_begin[c + 1], cell_begin[c], cell_begin[c + 1], true);
    // The 13 of its 26 neighbours that come after it in key order: each two cells once.
    for (int64_t dz = 0; dz <= 1; ++dz) {
      for (int64_t dy = (dz == 0 ? 0 : -1); dy <= 1; ++dy) {
        for (int64_t dx = (dz == 0 && dy == 0 ? 1 : -1); dx <= 1; ++dx) {
          const int64_t other_key = cell_keys[c] + key_of(dx, dy, dz);
          const auto found =
              std::lower_bound(cell_keys.begin() + c + 1, cell_keys.end(), other_key);
          if (found == cell_keys.end() || *found != other_key) continue;
          const size_t o = static_cast<size_t>(found - cell_keys.begin());
          compare(cell_begin[c], cell_begin[c + 1], cell_begin[o], cell_begin[o + 1], false);
        }
      }
    }
  }
}

}  // namespace

NeighbourLists NeighboursWithin(const std::vector<Eigen::Vector3f>& points, float radius_sq) {
  const size_t n = points.size();
  NeighbourLists lists;
  lists.start.assign(n + 1, 0);
  std::vector<std::pair<int, int>> pairs;  // each way
  pairs.reserve(n * 32);
  ForEachPairWithin(points, radius_sq, [&](int i, int j) {
    pairs.emplace_back(i, j);
    pairs.emplace_back(j, i);
  });
  for (size_t i = 0; i < n; ++i) ++lists.start[i + 1];  // itself
  for (const auto& [i, j] : pairs) ++lists.start[i + 1];
  for (size_t i = 0; i < n; ++i) lists.start[i + 1] += lists.start[i];
  lists.indices.resize(pairs.size() + n);
  std::vector<int> filled(lists.start.begin(), lists.start.end() - 1);
  for (size_t i = 0; i < n; ++i) lists.indices[filled[i]++] = static_cast<int>(i);
  for (const auto& [i, j] : pairs) lists.indices[filled[i]++] = j;
  for (size_t i = 0; i < n; ++i) {
    std::sort(lists.indices.begin() + lists.start[i], lists.indices.begin() + lists.start[i + 1]);
  }
  return lists;
}

std::vector<int> ClusterByDistance(const std::vector<Eigen::Vector3f>& points, float tolerance_m) {
  // Union-find over the pairs within the tolerance, then clusters numbered by first point.
  std::vector<int> parent(points.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  ForEachPairWithin(points, tolerance_m * tolerance_m, [&](int i, int j) {
    const int a = root(i), b = root(j);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  });
  std::vector<int> cluster(points.size(), -1);
  int clusters = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const int r = root(static_cast<int>(i));
    cluster[i] = cluster[r] >= 0 ? cluster[r] : (cluster[r] = clusters++);
  }
  return cluster;
}

std::vector<Eigen::Vector3f> Subsample(const std::vector<Eigen::Vector3f>& points,
                                       size_t max_points) {
  if (points.size() <= max_points || max_points == 0) return points;
  const size_t stride = (points.size() + max_points - 1) / max_points;
  std::vector<Eigen::Vector3f> out;
  out.reserve(max_points);
  for (size_t i = 0; i < points.size(); i += stride) out.push_back(points[i]);
  return out;
}

}  // namespace afford
