#pragma once
// Small helpers on sets of points.

#include <Eigen/Geometry>
#include <vector>

namespace afford {

inline std::vector<Eigen::Vector3f> Transformed(const std::vector<Eigen::Vector3f>& points,
                                                const Eigen::Isometry3f& t) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  for (const Eigen::Vector3f& p : points) out.push_back(t * p);
  return out;
}

// The mean, summed in double; zero for no points.
inline Eigen::Vector3d Centroid(const std::vector<Eigen::Vector3f>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) sum += p.cast<double>();
  return points.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(points.size()));
}

}  // namespace afford
