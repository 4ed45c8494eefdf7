#include "core/recognition/symmetry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/geometry/nearest_points.h"

namespace afford {

bool RoundAxes::About(const Eigen::Vector3d& direction) const {
  if (Everywhere()) return true;
  const Eigen::Vector3d d = direction.normalized();
  for (const Eigen::Vector3d& axis : axes) {
    if (std::abs(axis.dot(d)) > std::cos(3.0 * M_PI / 180)) return true;
  }
  return false;
}

RoundAxes FindRoundAxes(const std::vector<Eigen::Vector3f>& surface, double tolerance_m) {
  RoundAxes round;
  if (surface.size() < 100) return round;
  for (const Eigen::Vector3f& p : surface) round.centre += p.cast<double>();
  round.centre /= static_cast<double>(surface.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : surface) {
    const Eigen::Vector3d q = p.cast<double>() - round.centre;
    scatter += q * q.transpose();
  }
  const Eigen::Matrix3d axes =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors();
  const NearestPoints index(surface);
  const std::vector<Eigen::Vector3f> sample = Subsample(surface, 600);
  // The points are only so dense (a large model's views are subsampled more): a turned point
  // may land up to the gap between points from the nearest, so the gaps widen the tolerance.
  std::vector<float> gaps;
  for (const Eigen::Vector3f& p : sample) {
    int indices[NearestPoints::kFew];
    float sqs[NearestPoints::kFew], beyond_sq = 0;
    if (index.NearestFew(p, 0.05f * 0.05f, indices, sqs, &beyond_sq) >= 2)
      gaps.push_back(std::sqrt(sqs[1]));
  }
  if (gaps.empty()) return round;
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const float limit = static_cast<float>(tolerance_m) + 1.5f * gaps[gaps.size() / 2];
  const float limit_sq = limit * limit;
  const Eigen::Vector3f centre = round.centre.cast<float>();
  for (int a = 0; a < 3; ++a) {
    bool round_about = true;
    for (const double degrees : {25.0, 90.0, 155.0}) {
      const Eigen::Matrix3f turn =
          Eigen::AngleAxisf(static_cast<float>(degrees * M_PI / 180), axes.col(a).cast<float>())
              .toRotationMatrix();
      size_t off = 0;
      for (const Eigen::Vector3f& p : sample)
        off += !index.AnyWithin(centre + turn * (p - centre), limit_sq);
      if (off > sample.size() / 100) {
        round_about = false;
        break;
      }
    }
    if (round_about) round.axes.push_back(axes.col(a));
  }
  return round;
}

}  // namespace afford
