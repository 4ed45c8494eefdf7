#include "core/recognition/icp.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace afford {

namespace {

// The rigid motion that best maps `from` onto `to` in the least-squares sense (Umeyama 1991
// without scale), from the 3 x 3 moments: Eigen::umeyama on dynamic-size maps allocates and
// runs general matrix products in every ICP step.
Eigen::Isometry3f RigidFit(const std::vector<Eigen::Vector3f>& from,
                           const std::vector<Eigen::Vector3f>& to) {
  Eigen::Vector3f mean_from = Eigen::Vector3f::Zero(), mean_to = Eigen::Vector3f::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    mean_from += from[i];
    mean_to += to[i];
  }
  mean_from /= static_cast<float>(from.size());
  mean_to /= static_cast<float>(from.size());
  Eigen::Matrix3f covariance = Eigen::Matrix3f::Zero();  // to against from, both centred
  for (size_t i = 0; i < from.size(); ++i)
    covariance += (to[i] - mean_to) * (from[i] - mean_from).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3f> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3f sign = Eigen::Vector3f::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0)
    sign.z() = -1;  // no reflection
  const Eigen::Matrix3f rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  Eigen::Isometry3f fit = Eigen::Isometry3f::Identity();
  fit.linear() = rotation;
  fit.translation() = mean_to - rotation * mean_from;
  return fit;
}

// The rigid motion (rotation about `normal` and translation across it) that best maps `from`
// onto `to`: 2-D Procrustes in a frame whose z is the normal.
Eigen::Isometry3f PlanarFit(const std::vector<Eigen::Vector3f>& from,
                            const std::vector<Eigen::Vector3f>& to, const Eigen::Vector3f& normal) {
  const Eigen::Matrix3f plane_from_camera =
      Eigen::Quaternionf::FromTwoVectors(normal, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  Eigen::Vector2f mean_from = Eigen::Vector2f::Zero(), mean_to = Eigen::Vector2f::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    mean_from += (plane_from_camera * from[i]).head<2>();
    mean_to += (plane_from_camera * to[i]).head<2>();
  }
  mean_from /= static_cast<float>(from.size());
  mean_to /= static_cast<float>(from.size());
  double sxx = 0, sxy = 0;  // sum of dot and cross products of the centred pairs
  for (size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector2f a = (plane_from_camera * from[i]).head<2>() - mean_from;
    const Eigen::Vector2f b = (plane_from_camera * to[i]).head<2>() - mean_to;
    sxx += a.dot(b);
    sxy += a.x() * b.y() - a.y() * b.x();
  }
  const float angle = static_cast<float>(std::atan2(sxy, sxx));
  const Eigen::Matrix2f r = Eigen::Rotation2Df(angle).toRotationMatrix();
  Eigen::Isometry3f in_plane = Eigen::Isometry3f::Identity();
  in_plane.linear().topLeftCorner<2, 2>() = r;
  in_plane.translation().head<2>() = mean_to - r * mean_from;
  Eigen::Isometry3f to_plane = Eigen::Isometry3f::Identity();
  to_plane.linear() = plane_from_camera;
  return to_plane.inverse() * in_plane * to_plane;
}

}  // namespace

IcpResult AlignIcp(const std::vector<Eigen::Vector3f>& source, const NearestPoints& target,
                   const Eigen::Isometry3f& start, const IcpOptions& options) {
  IcpResult result;
  result.target_from_source = start;
  const float max_sq = options.max_distance_m * options.max_distance_m;
  std::vector<Eigen::Vector3f> from, to;
  from.reserve(source.size());
  to.reserve(source.size());
  // Late steps move a point little, and one that moved less than half the gap between its
  // nearest and its kFew-th nearest target point since it was asked for still has its nearest
  // among the few found then (triangle inequality): they are compared, the tree is not asked,
  // and the correspondences are the same.
  constexpr int kFew = NearestPoints::kFew;
  struct Asked {
    Eigen::Vector3f at;
    int count = 0;
    int nearest[kFew];
    float keeps_within = -1;  // half the gap, less a margin for rounding; <= 0: ask again
  };
  // The few cost more to find than the nearest: over 4 steps (the coarse alignments) asking
  // for the nearest each time is cheaper (a callgrind count of recognition).
  const bool reuse = options.iterations > 4;
  std::vector<Asked> asked(reuse ? source.size() : 0);
  for (int it = 0; it < options.iterations; ++it) {
    from.clear();
    to.clear();
    for (size_t i = 0; i < source.size(); ++i) {
      const Eigen::Vector3f moved = result.target_from_source * source[i];
      int j = -1;
      if (!reuse) {
        j = target.Nearest(moved, max_sq, nullptr);
      } else if (Asked& a = asked[i]; a.keeps_within > 0 && (moved - a.at).squaredNorm() <
                                                                a.keeps_within * a.keeps_within) {
        float best_sq = max_sq;  // within the maximum distance only, as Nearest
        for (int f = 0; f < a.count; ++f) {
          const float sq = (moved - target.points()[a.nearest[f]]).squaredNorm();
          if (sq < best_sq) {
            best_sq = sq;
            j = a.nearest[f];
          }
        }
      } else {
        float sqs[kFew], beyond_sq = 0;
        a.at = moved;
        a.count = target.NearestFew(moved, max_sq, a.nearest, sqs, &beyond_sq);
        a.keeps_within = a.count > 0 ? (std::sqrt(beyond_sq) - std::sqrt(sqs[0])) / 2 - 1e-6f : -1;
        if (a.count > 0) j = a.nearest[0];
      }
      if (j < 0) continue;
      from.push_back(moved);
      to.push_back(target.points()[j]);
    }
    result.iterations = it + 1;
    result.correspondences = static_cast<int>(from.size());
    if (from.size() < 3) {
      result.converged = false;
      return result;
    }
    Eigen::Isometry3f step = Eigen::Isometry3f::Identity();
    if (options.plane_normal) {
      step = PlanarFit(from, to, options.plane_normal->normalized());
    } else {
      step = RigidFit(from, to);
    }
    result.target_from_source = step * result.target_from_source;
    // How far the step moves a point at the correspondences' spread: small means done.
    const double moved = (step.matrix() - Eigen::Matrix4f::Identity()).squaredNorm();
    if (moved < options.epsilon) break;
  }
  result.converged = true;
  return result;
}

}  // namespace afford
