#include "sim/pose_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace afford {

double AddS(const std::vector<Eigen::Vector3d>& model_points, const Eigen::Isometry3d& estimate,
            const Eigen::Isometry3d& truth) {
  if (model_points.empty()) return 0;
  std::vector<Eigen::Vector3d> true_points;
  true_points.reserve(model_points.size());
  for (const Eigen::Vector3d& q : model_points) true_points.push_back(truth * q);
  double sum = 0;
  for (const Eigen::Vector3d& p : model_points) {
    const Eigen::Vector3d a = estimate * p;
    double nearest = std::numeric_limits<double>::max();
    for (const Eigen::Vector3d& q : true_points) nearest = std::min(nearest, (a - q).squaredNorm());
    sum += std::sqrt(nearest);
  }
  return sum / static_cast<double>(model_points.size());
}

}  // namespace afford
