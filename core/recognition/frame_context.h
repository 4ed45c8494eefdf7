#pragma once
// Internal to core/recognition: one frame as every stage sees it, and the steps they share:
// refine a pose by ICP and verify it against the frame, find the view the camera sees a posed
// model from, slide a pose over its cluster, measure how low a pose reaches.

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/nearest_points.h"
#include "core/recognition/frame_recognition.h"
#include "core/recognition/icp.h"
#include "core/recognition/model_measures.h"
#include "core/recognition/model_views.h"
#include "core/recognition/recognition_options.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/verification.h"

namespace afford::recognition_internal {

// A cluster as described for matching: its downsampled points, indexed, and its signatures.
struct DescribedCluster {
  std::unique_ptr<NearestPoints> index;
  std::vector<ViewSignature> signatures;
  size_t first_match = 0;    // where its signatures' matches start in the round's matches
  float distance_scale = 1;  // FrameContext::DistanceScale at its depth
};

// What a stage needs of the cluster it works on.
struct ClusterInFrame {
  const NearestPoints& points;  // downsampled
  const TablePlane& support;    // the surface it stands on
  OwnPixels own;                // which pixels are its own (none without a camera)
  // The options' distances (ICP cut-offs, inlier and overlap distances, sinking and resting
  // bounds) are multiplied by this at the cluster's depth (FrameContext::DistanceScale).
  float distance_scale = 1;
  // Measured once by Of: its points' centroid, and the height over `support` that all but its
  // lowest 2% stand above (every start of the pose search is centred with both).
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  float lowest_m = 0;

  static ClusterInFrame Of(const NearestPoints& points, const TablePlane& support, OwnPixels own,
                           float distance_scale);
};

// A hypothesis's score and its halves from its verification.
void TakeVerification(const Verification& v, ObjectHypothesis& h);

// Which of a view's points ICP moves: up to RefinementOptions::icp_points of them, or only
// those the camera would see inside the image (FrameContext::PointsInImage).
enum class IcpSource { kSubsampled, kInImage };

// A refined pose: `camera_from_view` moves the view's points, `camera_from_object` the model.
struct Refined {
  Eigen::Isometry3f camera_from_view = Eigen::Isometry3f::Identity();
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  Verification verification;
};

// Thread-safe: every method is const, and what is made when first needed is made once.
class FrameContext {
 public:
  FrameContext(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
               const std::vector<RecognitionModel>& models, const RecognitionOptions& options);

  const OrganizedCloud& cloud() const { return cloud_; }
  const SceneSegmentation& segmentation() const { return segmentation_; }
  const std::vector<RecognitionModel>& models() const { return models_; }
  const RecognitionOptions& options() const { return options_; }
  int kind() const { return kind_; }  // the descriptor's index
  // With the camera known, a hypothesis is checked against the frame (free space included);
  // without it (a bare cloud), only against the cluster's points.
  bool in_frame() const { return in_frame_; }
  const FrameVerificationOptions& frame_check() const { return frame_check_; }
  // The frame check of `model` on `cluster`: a cluster point is explained by a model point
  // within the inlier distance times the cluster's distance scale, and at least the spacing of
  // the model's kept view points (a large model's views are kept sparser).
  FrameVerificationOptions CheckFor(int model, const ClusterInFrame& cluster) const;
  // How much farther than the options say a point of a cluster at `depth_m` may lie from the
  // surface that explains it: 1, or the frame's measured depth noise there (it grows with the
  // square of the depth) times kNoiseInliers over the inlier distance when that is larger.
  // A Kinect's noise at 3 m is 25 mm, three times the 8 mm inlier distance.
  static constexpr double kNoiseInliers = 2.5;
  float DistanceScale(float depth_m) const;

  // CANCELLED or DEADLINE_EXCEEDED when the options say so.
  absl::Status CheckBudget() const;

  // `view` moved by `camera_from_view`, verified against the cluster in the frame.
  Verification Verify(int model, const ClusterInFrame& cluster, const ModelView& view,
                      const Eigen::Isometry3f& camera_from_view) const;

  // ICP of `view`'s points from `camera_from_view` onto the cluster, then verification. None
  // when ICP does not converge, or when `keep` (given) refuses the refined model pose before it
  // is verified. `timings` (given) gets the ICP and verification times.
  std::optional<Refined> RefineAndVerify(
      int model, const ClusterInFrame& cluster, const ModelView& view,
      const Eigen::Isometry3f& camera_from_view, const IcpOptions& icp, IcpSource source,
      const std::function<bool(const Eigen::Isometry3d&)>& keep = {},
      RecognitionTimings* timings = nullptr) const;
  // The same from a model pose, with the view the camera sees it from.
  std::optional<Refined> RefineAndVerifyPose(
      int model, const ClusterInFrame& cluster, const Eigen::Isometry3d& camera_from_object,
      const IcpOptions& icp, IcpSource source,
      const std::function<bool(const Eigen::Isometry3d&)>& keep = {}) const;

  // The view the camera sees the model from at `camera_from_object`, and its surface so.
  const ModelView& SeenView(int model, const Eigen::Isometry3d& camera_from_object) const;
  std::vector<Eigen::Vector3f> SeenSurface(int model,
                                           const Eigen::Isometry3d& camera_from_object) const;

  // `start` slid along the cluster's support until the centroid of its seen surface (the part
  // the cluster could hold) is over the cluster's.
  Eigen::Isometry3d CentredOver(int model, const ClusterInFrame& cluster,
                                Eigen::Isometry3d start) const;
  // The lowest point of the model at `camera_from_object` over `support` (negative: below).
  float LowestOver(const TablePlane& support, int model,
                   const Eigen::Isometry3d& camera_from_object) const;
  // Its lowest and highest points over `support`.
  std::pair<float, float> HeightsOver(const TablePlane& support, int model,
                                      const Eigen::Isometry3d& camera_from_object) const;
  // Whether at least SplitOptions::seen_whole_share of `surface` (seen from the camera) lies
  // inside the image; true without a camera.
  bool SeenWhole(const std::vector<Eigen::Vector3f>& surface) const;
  bool InImage(const Eigen::Vector3f& point_in_camera) const;  // false when the camera is unknown
  // Up to `max_points` of the view's points (for ICP or an overlap check from
  // `camera_from_view`): those the camera would see inside the image (the cluster has nothing
  // beyond its border). None when less than half of them are: a pose mostly out of sight is
  // not judged (of clutter or furniture cut by the border some model can be made to fit what
  // is seen).
  std::vector<Eigen::Vector3f> PointsInImage(const ModelView& view,
                                             const Eigen::Isometry3f& camera_from_view,
                                             size_t max_points) const;

  // The model's surface samples and principal axes (MeasureShape); the stable poses worth
  // searching (PosesToSearch at SetDownOptions::probable_pose_share). From the model's own
  // measures (RecognitionModel::measures) when they were made with these options, else made
  // when first needed, by any thread.
  const ModelShape& ShapeOf(int model) const;
  const std::vector<size_t>& SearchedPosesOf(int model) const;
  // The model's measures when they were made with these options; null otherwise.
  const ModelMeasures* MeasuresOf(int model) const;

 private:
  const OrganizedCloud& cloud_;
  const SceneSegmentation& segmentation_;
  const std::vector<RecognitionModel>& models_;
  const RecognitionOptions& options_;
  const int kind_;
  const bool in_frame_;
  // Segmentations made by hand may carry no per-pixel labels.
  const bool labelled_;
  std::vector<uint8_t> support_pixels_;  // per pixel: on a supporting surface
  std::vector<ViewDirections> directions_;
  FrameVerificationOptions frame_check_;
  mutable std::vector<ModelShape> shapes_;
  mutable std::vector<std::once_flag> shaped_;
  mutable std::vector<std::vector<size_t>> searched_poses_;
  mutable std::vector<std::once_flag> poses_grouped_;
};

}  // namespace afford::recognition_internal
