#pragma once
// Nearest-point queries on small clouds (an object's cluster, a model view), all pairs within a
// radius, Euclidean clustering and subsampling: the inner loops of recognition, pose refinement
// and label import. A nanoflann k-d tree answers a query in well under a microsecond, several
// times faster than PCL's FLANN wrapper.

#include <Eigen/Geometry>
#include <memory>
#include <vector>

namespace afford {

class NearestPoints {
 public:
  explicit NearestPoints(std::vector<Eigen::Vector3f> points);
  ~NearestPoints();
  NearestPoints(const NearestPoints&) = delete;
  NearestPoints& operator=(const NearestPoints&) = delete;

  // The nearest point's index, or -1 when none lies within sqrt(max_sq); `sq` gets its
  // squared distance.
  int Nearest(const Eigen::Vector3f& query, float max_sq, float* sq) const;
  // Whether any point lies within sqrt(max_sq) (as Nearest(...) >= 0), stopping at the first
  // one found: a count of explained points needs no distances.
  bool AnyWithin(const Eigen::Vector3f& query, float max_sq) const;
  // The up to kFew nearest points within sqrt(max_sq), nearest first, into `indices` and
  // `sqs` (squared distances); returns how many. `beyond_sq` gets a squared distance that every
  // other point lies at least as far as: the last one's when kFew were found, else max_sq.
  static constexpr int kFew = 4;
  int NearestFew(const Eigen::Vector3f& query, float max_sq, int* indices, float* sqs,
                 float* beyond_sq) const;
  // Indices of every point within sqrt(radius_sq), unordered.
  void WithinRadius(const Eigen::Vector3f& query, float radius_sq, std::vector<int>& out) const;
  const std::vector<Eigen::Vector3f>& points() const { return points_; }

 private:
  struct Index;
  std::vector<Eigen::Vector3f> points_;
  std::unique_ptr<Index> index_;
};

// Every point's neighbours closer than sqrt(radius_sq), itself included, in index order: the
// neighbours of point i are indices[start[i]] .. indices[start[i + 1] - 1].
struct NeighbourLists {
  std::vector<int> start;
  std::vector<int> indices;
  size_t size() const { return start.empty() ? 0 : start.size() - 1; }
  const int* begin(size_t i) const { return indices.data() + start[i]; }
  const int* end(size_t i) const { return indices.data() + start[i + 1]; }
  size_t count(size_t i) const { return static_cast<size_t>(start[i + 1] - start[i]); }
};

// All the pairs at once, on a grid of radius-sized cells where each pair of neighbouring cells
// is compared once: several times faster than a radius query per point (normals, clustering).
// The distances are computed as the k-d tree computes them, so the lists hold the same points.
NeighbourLists NeighboursWithin(const std::vector<Eigen::Vector3f>& points, float radius_sq);

// Euclidean clustering: points closer than `tolerance_m` (directly or through others) share a
// cluster. Returns each point's cluster, 0..clusters-1, numbered by first point.
std::vector<int> ClusterByDistance(const std::vector<Eigen::Vector3f>& points, float tolerance_m);

// Every n-th point, so that at most `max_points` remain.
std::vector<Eigen::Vector3f> Subsample(const std::vector<Eigen::Vector3f>& points,
                                       size_t max_points);

}  // namespace afford
