#pragma once
// What recognition measures of a model once rather than in every frame: points of its surface
// and their principal axes, the stable poses the pose search tries, and how large the model
// stands in each. The service's catalogue measures a model when its views are made
// (MeasureModel); a model given without them is measured in each frame that needs them.

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "core/recognition/model_views.h"
#include "core/recognition/segmentation.h"

namespace afford {

// Points of a model's surface (model frame) and their principal axes.
struct ModelShape {
  std::vector<Eigen::Vector3f> samples;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns
};
// Every twelfth view or so, 60 points of each: enough to find how low a pose reaches.
ModelShape MeasureShape(const ModelViews& views);

// The stable poses worth searching: the likeliest pose of each group at least `probable_share`
// probable, largest first, then every other pose that probable itself.
std::vector<size_t> PosesToSearch(const RecognitionModel& model, double probable_share);

// The height over the support (the 98th percentile) and the footprint's two extents (along its
// principal axes, longest first, the 10th to the 90th percentile) of `points` on `support`.
struct StandingSize {
  double height_m = 0;
  double long_m = 0, short_m = 0;
  double inner_long_m = 0;  // the long extent from the 10th to the 90th percentile
};
StandingSize SizeOnSupport(const std::vector<Eigen::Vector3f>& points, const TablePlane& support);
// The same of a model resting in the stable pose whose up (model frame) is `up`, from its
// surface samples (the whole range).
StandingSize SizeInPose(const std::vector<Eigen::Vector3f>& samples, const Eigen::Vector3d& up);
// SizeInPose of the model's `shape` in each of `poses` (indices into its stable poses).
std::vector<StandingSize> SizesInPoses(const RecognitionModel& model, const ModelShape& shape,
                                       const std::vector<size_t>& poses);

struct ModelMeasures {
  ModelShape shape;
  double probable_share = 0;  // what `searched_poses` were chosen with
  std::vector<size_t> searched_poses;
  std::vector<StandingSize> sizes;  // standing in each of `searched_poses`
};
// At the default SetDownOptions::probable_pose_share.
std::shared_ptr<const ModelMeasures> MeasureModel(const RecognitionModel& model);
ModelMeasures MeasureModel(const RecognitionModel& model, double probable_share);

}  // namespace afford
