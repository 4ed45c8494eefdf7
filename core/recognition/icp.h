#pragma once
// Rigid ICP of a small cloud onto another's nearest points, free or planar: the refinement step
// of recognition and of pose refinement.

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "core/geometry/nearest_points.h"

namespace afford {

struct IcpOptions {
  int iterations = 30;
  float max_distance_m = 0.02f;  // correspondences farther apart are ignored
  double epsilon = 1e-7;         // stop when a step moves points less than this (metres, squared)
  // Planar ICP: only rotation about this normal and translation across it (an object that
  // rests on a table slides and turns on it, it does not tilt).
  std::optional<Eigen::Vector3f> plane_normal;
};

struct IcpResult {
  Eigen::Isometry3f target_from_source = Eigen::Isometry3f::Identity();
  bool converged = false;  // at least 3 correspondences in the last step
  int iterations = 0;
  int correspondences = 0;
};

// Aligns `source` (its own frame) onto the target's points, starting from `start`.
IcpResult AlignIcp(const std::vector<Eigen::Vector3f>& source, const NearestPoints& target,
                   const Eigen::Isometry3f& start, const IcpOptions& options);

}  // namespace afford
