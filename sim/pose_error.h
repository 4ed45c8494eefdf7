#pragma once
// How far an estimated pose is from the true one, for tests and benchmarks with ground truth.

#include <Eigen/Geometry>
#include <vector>

namespace afford {

// ADD-S (Hinterstoisser et al. 2012): the mean distance from each model point under the
// estimate to the nearest model point under the truth, so that a symmetric object turned about
// its symmetry scores near zero. Quadratic in the points (a few hundred surface samples).
double AddS(const std::vector<Eigen::Vector3d>& model_points, const Eigen::Isometry3d& estimate,
            const Eigen::Isometry3d& truth);

}  // namespace afford
