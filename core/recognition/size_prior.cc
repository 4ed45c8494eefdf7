#include "core/recognition/size_prior.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <tuple>

namespace afford::recognition_internal {
namespace {

constexpr double kHeightShare = 0.1;  // of the model's height: meshes and poses are not exact
constexpr double kFootprintLogTolerance = 0.25;  // a part of the footprint may be hidden
constexpr size_t kPosesPerModel = 2;  // the closest fits: a model's other poses rarely give it

// The values' q-quantile (q in [0, 1]); 0 for none.
double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

// Extents of points given as (a, b) coordinates in a plane along their principal axes, from
// the `low` to the `high` quantile; longest first.
std::pair<double, double> FootprintExtents(const std::vector<Eigen::Vector2d>& flat, double low,
                                           double high) {
  if (flat.size() < 2) return {0, 0};
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : flat) mean += p;
  mean /= static_cast<double>(flat.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& p : flat) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::Matrix2d axes =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter).eigenvectors();
  double extent[2];
  for (int a = 0; a < 2; ++a) {
    std::vector<double> along;
    along.reserve(flat.size());
    for (const Eigen::Vector2d& p : flat) along.push_back(axes.col(a).dot(p - mean));
    extent[a] = Quantile(along, high) - Quantile(along, low);
  }
  return {std::max(extent[0], extent[1]), std::min(extent[0], extent[1])};
}

// Two unit vectors spanning the plane normal to `n`.
std::pair<Eigen::Vector3d, Eigen::Vector3d> PlaneBasis(const Eigen::Vector3d& n) {
  const Eigen::Vector3d a = n.unitOrthogonal();
  return {a, n.cross(a)};
}

}  // namespace

StandingSize SizeOnSupport(const std::vector<Eigen::Vector3f>& points, const TablePlane& support) {
  StandingSize size;
  if (points.empty()) return size;
  const Eigen::Vector3d n = support.normal.cast<double>();
  const auto [a, b] = PlaneBasis(n);
  std::vector<double> heights;
  std::vector<Eigen::Vector2d> flat;
  for (const Eigen::Vector3f& p : points) {
    heights.push_back(support.SignedDistance(p));
    flat.emplace_back(a.dot(p.cast<double>()), b.dot(p.cast<double>()));
  }
  size.height_m = Quantile(heights, 0.98);
  std::tie(size.long_m, size.short_m) = FootprintExtents(flat, 0.1, 0.9);
  size.inner_long_m = size.long_m;
  return size;
}

StandingSize SizeInPose(const std::vector<Eigen::Vector3f>& samples, const Eigen::Vector3d& up) {
  StandingSize size;
  if (samples.empty()) return size;
  const Eigen::Vector3d n = up.normalized();
  const auto [a, b] = PlaneBasis(n);
  double low = INFINITY, high = -INFINITY;
  std::vector<Eigen::Vector2d> flat;
  for (const Eigen::Vector3f& p : samples) {
    const Eigen::Vector3d q = p.cast<double>();
    low = std::min(low, n.dot(q));
    high = std::max(high, n.dot(q));
    flat.emplace_back(a.dot(q), b.dot(q));
  }
  size.height_m = high - low;
  std::tie(size.long_m, size.short_m) = FootprintExtents(flat, 0, 1);
  size.inner_long_m = FootprintExtents(flat, 0.1, 0.9).first;
  return size;
}

PoseSizes::PoseSizes(const FrameContext& frame)
    : frame_(frame), sizes_(frame.models().size()), measured_(frame.models().size()) {}

const std::vector<StandingSize>& PoseSizes::Of(int model) const {
  std::call_once(measured_[model], [&] {
    const ModelShape& shape = frame_.ShapeOf(model);
    for (const size_t pose : frame_.SearchedPosesOf(model))
      sizes_[model].push_back(SizeInPose(shape.samples, frame_.models()[model].stable_ups[pose]));
  });
  return sizes_[model];
}

std::vector<SizeFit> SizeCompatibleModels(const PoseSizes& sizes, const ClusterInFrame& cluster,
                                          int most) {
  return ModelsOfSize(sizes, SizeOnSupport(cluster.points.points(), cluster.support),
                      cluster.distance_scale * sizes.frame().options().acceptance.inlier_distance_m,
                      most);
}

std::vector<SizeFit> ModelsOfSize(const PoseSizes& sizes, const StandingSize& seen, double noise,
                                  int most) {
  std::vector<SizeFit> fits;
  if (most <= 0) return fits;
  const FrameContext& frame = sizes.frame();
  for (size_t m = 0; m < frame.models().size(); ++m) {
    const int model = static_cast<int>(m);
    const std::vector<size_t>& searched = frame.SearchedPosesOf(model);
    const std::vector<StandingSize>& in_pose = sizes.Of(model);
    std::vector<std::pair<double, size_t>> poses;
    for (size_t k = 0; k < searched.size(); ++k) {
      const size_t pose = searched[k];
      const StandingSize& size = in_pose[k];
      const double height_tolerance = kHeightShare * size.height_m + noise;
      const double height_off = std::abs(seen.height_m - size.height_m) / height_tolerance;
      // The camera sees the front of a footprint: the cluster's may be smaller, not larger
      // (its inner 80%: a cluster carries some of the floor round it).
      const bool fits_footprint =
          seen.long_m <= size.long_m + noise && seen.short_m <= size.short_m + noise;
      // Ranked by height, then by the footprint's long side (seen across the view from most
      // directions), both as inner 80%: the samples cover the model as the cluster does its
      // seen side.
      const double long_off =
          std::abs(std::log(std::max(seen.long_m, 1e-3) / std::max(size.inner_long_m, 1e-3))) /
          kFootprintLogTolerance;
      if (height_off <= 1 && fits_footprint) poses.push_back({height_off + long_off, pose});
    }
    if (poses.empty()) continue;
    std::sort(poses.begin(), poses.end());
    SizeFit fit;
    fit.model = model;
    fit.mismatch = poses.front().first;
    for (const auto& [off, pose] : poses) {
      if (fit.poses.size() < kPosesPerModel) fit.poses.push_back(pose);
    }
    fits.push_back(std::move(fit));
  }
  std::stable_sort(fits.begin(), fits.end(),
                   [](const SizeFit& x, const SizeFit& y) { return x.mismatch < y.mismatch; });
  if (fits.size() > static_cast<size_t>(most)) fits.resize(static_cast<size_t>(most));
  return fits;
}

}  // namespace afford::recognition_internal
