#include "core/geometry/oriented_box.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace afford {

OrientedBox BoxOnSupport(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& up) {
  OrientedBox box;
  if (points.empty()) return box;
  const Eigen::Vector3d z = up.normalized();
  // Any horizontal pair, then turned to the points' principal directions in the plane.
  const Eigen::Vector3d helper =
      std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = z.cross(helper).normalized(), v = z.cross(u);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3f& p : points)
    mean += Eigen::Vector2d(u.dot(p.cast<double>()), v.dot(p.cast<double>()));
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector2d q =
        Eigen::Vector2d(u.dot(p.cast<double>()), v.dot(p.cast<double>())) - mean;
    scatter += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
  const Eigen::Vector2d major = solver.eigenvectors().col(1);  // the larger eigenvalue
  box.axes[0] = (major.x() * u + major.y() * v).normalized();
  box.axes[2] = z;
  box.axes[1] = z.cross(box.axes[0]);
  Eigen::Vector3d low = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d high = -low;
  for (const Eigen::Vector3f& p : points) {
    for (int a = 0; a < 3; ++a) {
      const double s = box.axes[a].dot(p.cast<double>());
      low[a] = std::min(low[a], s);
      high[a] = std::max(high[a], s);
    }
  }
  box.extents_m = high - low;
  const Eigen::Vector3d mid = (low + high) / 2;
  box.centre = mid[0] * box.axes[0] + mid[1] * box.axes[1] + mid[2] * box.axes[2];
  return box;
}

}  // namespace afford
