#include "core/stable_poses/pose_groups.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

namespace afford {

std::vector<StablePoseGroup> GroupStablePoses(const std::vector<Eigen::Vector3d>& stable_ups,
                                              const std::vector<double>& probabilities) {
  const size_t n = std::min(stable_ups.size(), probabilities.size());
  std::vector<Eigen::Vector3d> ups(n);
  for (size_t i = 0; i < n; ++i) ups[i] = stable_ups[i].normalized();
  std::vector<size_t> group(n);
  std::iota(group.begin(), group.end(), size_t{0});
  std::function<size_t(size_t)> root = [&](size_t i) {
    return group[i] == i ? i : group[i] = root(group[i]);
  };
  const double near_cos = std::cos(20.0 * M_PI / 180);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      if (ups[i].dot(ups[j]) >= near_cos) group[root(j)] = root(i);
    }
  }
  std::vector<StablePoseGroup> groups(n);
  std::vector<char> used(n, 0);
  for (size_t i = 0; i < n; ++i) {
    StablePoseGroup& g = groups[root(i)];
    g.share += probabilities[i];
    if (!used[root(i)] || probabilities[i] > probabilities[g.likeliest]) g.likeliest = i;
    used[root(i)] = 1;
  }
  std::vector<StablePoseGroup> out;
  for (size_t g = 0; g < n; ++g) {
    if (used[g]) out.push_back(groups[g]);
  }
  std::stable_sort(out.begin(), out.end(), [](const StablePoseGroup& a, const StablePoseGroup& b) {
    return a.share > b.share;
  });
  return out;
}

std::optional<int> MatchStablePose(const Eigen::Isometry3d& camera_from_object,
                                   const Eigen::Vector3f& table_normal_in_camera,
                                   const std::vector<Eigen::Vector3d>& stable_ups_in_model,
                                   double max_angle_deg) {
  const Eigen::Vector3d up_in_model =
      (camera_from_object.linear().transpose() * table_normal_in_camera.cast<double>())
          .normalized();
  std::optional<int> best;
  double best_angle = max_angle_deg;
  for (size_t i = 0; i < stable_ups_in_model.size(); ++i) {
    const double c = std::clamp(stable_ups_in_model[i].normalized().dot(up_in_model), -1.0, 1.0);
    const double angle = std::acos(c) * 180 / M_PI;
    if (angle <= best_angle) {
      best_angle = angle;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace afford
