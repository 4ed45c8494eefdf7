#include "core/recognition/model_measures.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/geometry/nearest_points.h"
#include "core/geometry/point_sets.h"
#include "core/recognition/recognition_options.h"
#include "core/stable_poses/pose_groups.h"

namespace afford {
namespace {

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

ModelShape MeasureShape(const ModelViews& model_views) {
  ModelShape shape;
  const std::vector<ModelView>& views = model_views.views;
  const size_t step = std::max<size_t>(1, views.size() / 12);
  for (size_t v = 0; v < views.size(); v += step) {
    const std::vector<Eigen::Vector3f> points = Transformed(
        Subsample(views[v].points, 60), views[v].view_from_model.inverse().cast<float>());
    shape.samples.insert(shape.samples.end(), points.begin(), points.end());
  }
  if (shape.samples.empty()) return shape;
  shape.centroid = Centroid(shape.samples);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : shape.samples) {
    const Eigen::Vector3d q = p.cast<double>() - shape.centroid;
    scatter += q * q.transpose();
  }
  shape.axes = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors();
  return shape;
}

std::vector<size_t> PosesToSearch(const RecognitionModel& m, double probable_share) {
  std::vector<StablePoseGroup> grouped;  // only when the catalogue did not group them
  if (!m.stable_pose_groups) grouped = GroupStablePoses(m.stable_ups, m.stable_probabilities);
  std::vector<size_t> searched;
  for (const StablePoseGroup& group : m.stable_pose_groups ? *m.stable_pose_groups : grouped) {
    if (group.share >= probable_share) searched.push_back(group.likeliest);
  }
  // And every pose probable on its own: a group links poses up to 20 degrees apart in a
  // chain, and an upside-down bed tilted one way on its posts is not the same pose as the
  // bed tilted the other way (the search turns a pose about the support's normal only).
  for (size_t i = 0; i < m.stable_ups.size() && i < m.stable_probabilities.size(); ++i) {
    if (m.stable_probabilities[i] >= probable_share &&
        std::find(searched.begin(), searched.end(), i) == searched.end())
      searched.push_back(i);
  }
  return searched;
}

std::vector<StandingSize> SizesInPoses(const RecognitionModel& model, const ModelShape& shape,
                                       const std::vector<size_t>& poses) {
  std::vector<StandingSize> sizes;
  for (const size_t pose : poses)
    sizes.push_back(SizeInPose(shape.samples, model.stable_ups[pose]));
  return sizes;
}

ModelMeasures MeasureModel(const RecognitionModel& model, double probable_share) {
  ModelMeasures measures;
  measures.shape = MeasureShape(*model.views);
  measures.probable_share = probable_share;
  measures.searched_poses = PosesToSearch(model, probable_share);
  measures.sizes = SizesInPoses(model, measures.shape, measures.searched_poses);
  return measures;
}

std::shared_ptr<const ModelMeasures> MeasureModel(const RecognitionModel& model) {
  return std::make_shared<const ModelMeasures>(
      MeasureModel(model, RecognitionOptions().set_down.probable_pose_share));
}

}  // namespace afford
