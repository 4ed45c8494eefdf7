#pragma once
// The bounding box of a set of points standing on a support: one axis along the support's up,
// the other two the principal directions of the points seen from above. What a robot can plan
// a grasp or an avoidance with when no model explains the points.

#include <Eigen/Geometry>
#include <array>
#include <vector>

namespace afford {

struct OrientedBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  // Unit, right-handed: axes[0] the longer horizontal extent, axes[1] the other, axes[2] up.
  std::array<Eigen::Vector3d, 3> axes = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                         Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d extents_m = Eigen::Vector3d::Zero();  // full side lengths along the axes
};

// The box of `points` with one axis along `up` (unit, the support's normal); empty points give
// a zero box at the origin.
OrientedBox BoxOnSupport(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& up);

}  // namespace afford
