#include "core/affordance/reorientation.h"

#include <algorithm>
#include <cmath>

namespace afford {

std::vector<ObjectAffordanceResult> AffordancesInPose(
    const std::vector<PoseAffordances>& per_pose,
    const std::vector<Eigen::Vector3d>& stable_ups_in_model,
    const Eigen::Matrix3d& frame_from_model, const Eigen::Vector3d& up_in_frame,
    std::optional<int> stable_pose) {
  const Eigen::Vector3d up = up_in_frame.normalized();
  std::vector<ObjectAffordanceResult> out;
  for (int a = 0; a < kAffordanceCount; ++a) {
    ObjectAffordanceResult result;
    result.affordance = kAllAffordances[a];
    // The nearest pose where it is available: the smallest turn of the object.
    int nearest = -1;
    double nearest_angle = 0;
    for (size_t q = 0; q < per_pose.size(); ++q) {
      if (per_pose[q][a].state != AffordanceState::kAvailable) continue;
      const Eigen::Vector3d target = (frame_from_model * stable_ups_in_model[q]).normalized();
      const double angle = std::acos(std::clamp(target.dot(up), -1.0, 1.0));
      if (nearest < 0 || angle < nearest_angle) {
        nearest = static_cast<int>(q);
        nearest_angle = angle;
      }
    }
    if (stable_pose && *stable_pose < static_cast<int>(per_pose.size())) {
      result.value = per_pose[*stable_pose][a];
    } else if (nearest >= 0) {
      // Not resting in a stable pose: whatever it affords somewhere is hidden (paper 000).
      result.value = per_pose[nearest][a];
      result.value.state = AffordanceState::kHidden;
    } else if (!per_pose.empty()) {
      result.value = per_pose[0][a];
    }
    if (result.value.state == AffordanceState::kHidden && nearest >= 0) {
      const Eigen::Vector3d target = frame_from_model * stable_ups_in_model[nearest];
      result.target_stable_pose = nearest;
      result.reorientation = Eigen::Quaterniond::FromTwoVectors(target, up).toRotationMatrix();
      result.reorientation_angle_rad = nearest_angle;
    }
    out.push_back(result);
  }
  return out;
}

}  // namespace afford
