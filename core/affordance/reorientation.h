#pragma once
// The affordances of an object as it lies: the states of the stable pose it rests in (or, out
// of every stable pose, what it affords somewhere is hidden), and for each hidden one the
// nearest stable pose where it is available with the rotation that brings the object there.

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <vector>

#include "core/affordance/affordances.h"

namespace afford {

// Per affordance (kAllAffordances order), the resolved state in one stable pose.
using PoseAffordances = std::array<ResolvedAffordance, kAffordanceCount>;

struct ObjectAffordanceResult {
  Affordance affordance = Affordance::kRollable;
  ResolvedAffordance value;
  // For a hidden affordance: the nearest stable pose where it is available, and the rotation
  // (in the frame of the object's pose) that turns the object from how it lies now into that
  // pose; its angle is the smallest turn of the up vector.
  int target_stable_pose = -1;
  Eigen::Matrix3d reorientation = Eigen::Matrix3d::Identity();
  double reorientation_angle_rad = 0;
};

// The affordances of a model lying with the support's up `up_in_frame` in `stable_pose` (or
// none), `frame_from_model` its rotation; `per_pose` and `stable_ups_in_model` per stable pose.
std::vector<ObjectAffordanceResult> AffordancesInPose(
    const std::vector<PoseAffordances>& per_pose,
    const std::vector<Eigen::Vector3d>& stable_ups_in_model,
    const Eigen::Matrix3d& frame_from_model, const Eigen::Vector3d& up_in_frame,
    std::optional<int> stable_pose);

}  // namespace afford
