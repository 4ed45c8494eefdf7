#include "core/recognition/frame_context.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/base/stopwatch.h"
#include "core/geometry/point_sets.h"

namespace afford::recognition_internal {

void TakeVerification(const Verification& v, ObjectHypothesis& h) {
  h.score = v.score;
  h.rmse_m = v.rmse_m;
  h.model_support = v.precision;
  h.cluster_explained = v.recall;
}

FrameContext::FrameContext(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
                           const std::vector<RecognitionModel>& models,
                           const RecognitionOptions& options)
    : cloud_(cloud),
      segmentation_(segmentation),
      models_(models),
      options_(options),
      kind_(static_cast<int>(options.matching.descriptor)),
      in_frame_(cloud.camera.fx_px > 0),
      labelled_(in_frame_ && segmentation.labels.size() == cloud.points.size()),
      support_pixels_(labelled_ ? segmentation.labels.size() : 0),
      shapes_(models.size()),
      shaped_(models.size()),
      searched_poses_(models.size()),
      poses_grouped_(models.size()) {
  for (size_t i = 0; i < support_pixels_.size(); ++i)
    support_pixels_[i] = segmentation.labels[i] == 0;
  for (const RecognitionModel& m : models) directions_.push_back(DirectionsOf(*m.views));
  frame_check_.inlier_m = options.acceptance.inlier_distance_m;
  frame_check_.depth_tolerance_at_1m =
      std::max(frame_check_.depth_tolerance_at_1m, kNoiseInliers * segmentation.axial_noise_at_1m);
  frame_check_.rmse = false;  // measured for the answers only
}

float FrameContext::DistanceScale(float depth_m) const {
  const double noise = segmentation_.axial_noise_at_1m * depth_m * depth_m;
  return static_cast<float>(
      std::max(1.0, kNoiseInliers * noise / options_.acceptance.inlier_distance_m));
}

FrameVerificationOptions FrameContext::CheckFor(int model, const ClusterInFrame& cluster) const {
  FrameVerificationOptions check = frame_check_;
  check.inlier_m = std::max(check.inlier_m * cluster.distance_scale,
                            static_cast<double>(models_[model].views->spacing_m));
  return check;
}

absl::Status FrameContext::CheckBudget() const {
  if (options_.cancelled && options_.cancelled())
    return absl::CancelledError("recognition cancelled");
  if (options_.deadline && std::chrono::steady_clock::now() > *options_.deadline) {
    return absl::DeadlineExceededError("recognition ran out of its deadline");
  }
  return absl::OkStatus();
}

Verification FrameContext::Verify(int model, const ClusterInFrame& cluster, const ModelView& view,
                                  const Eigen::Isometry3f& camera_from_view) const {
  const Eigen::Isometry3d camera_from_object =
      camera_from_view.cast<double>() * view.view_from_model;
  if (!in_frame_) {
    return VerifyAlignment(cluster.points, Transformed(view.points, camera_from_view),
                           CheckFor(model, cluster).inlier_m);
  }
  SupportSurface support;
  support.pixels = &support_pixels_;
  support.normal = cluster.support.normal;
  support.offset_m = cluster.support.offset_m;
  support.min_height_m *= cluster.distance_scale;
  const FrameVerification f =
      VerifyInFrame(cloud_, cluster.points,
                    VisibleSurface(*models_[model].views, directions_[model], camera_from_object),
                    CheckFor(model, cluster), labelled_ ? &support : nullptr,
                    cluster.own.piece_of != nullptr ? &cluster.own : nullptr);
  return {f.score, f.rmse_m, f.precision, f.recall};
}

std::optional<Refined> FrameContext::RefineAndVerify(
    int model, const ClusterInFrame& cluster, const ModelView& view,
    const Eigen::Isometry3f& camera_from_view, const IcpOptions& icp, IcpSource source,
    const std::function<bool(const Eigen::Isometry3d&)>& keep, RecognitionTimings* timings) const {
  auto stage = std::chrono::steady_clock::now();
  const size_t points = static_cast<size_t>(options_.refinement.icp_points);
  const IcpResult aligned =
      AlignIcp(source == IcpSource::kInImage ? PointsInImage(view, camera_from_view, points)
                                             : Subsample(view.points, points),
               cluster.points, camera_from_view, icp);
  if (timings != nullptr) timings->align_s += SecondsSince(stage);
  if (!aligned.converged) return std::nullopt;
  Refined refined;
  refined.camera_from_view = aligned.target_from_source;
  refined.camera_from_object = aligned.target_from_source.cast<double>() * view.view_from_model;
  if (keep && !keep(refined.camera_from_object)) return std::nullopt;
  stage = std::chrono::steady_clock::now();
  refined.verification = Verify(model, cluster, view, refined.camera_from_view);
  if (timings != nullptr) timings->verify_s += SecondsSince(stage);
  return refined;
}

std::optional<Refined> FrameContext::RefineAndVerifyPose(
    int model, const ClusterInFrame& cluster, const Eigen::Isometry3d& camera_from_object,
    const IcpOptions& icp, IcpSource source,
    const std::function<bool(const Eigen::Isometry3d&)>& keep) const {
  const ModelView& view = SeenView(model, camera_from_object);
  return RefineAndVerify(model, cluster, view,
                         (camera_from_object * view.view_from_model.inverse()).cast<float>(), icp,
                         source, keep);
}

const ModelView& FrameContext::SeenView(int model,
                                        const Eigen::Isometry3d& camera_from_object) const {
  return models_[model].views->views[NearestView(directions_[model], camera_from_object)];
}

std::vector<Eigen::Vector3f> FrameContext::SeenSurface(
    int model, const Eigen::Isometry3d& camera_from_object) const {
  return VisibleSurface(*models_[model].views, directions_[model], camera_from_object);
}

ClusterInFrame ClusterInFrame::Of(const NearestPoints& points, const TablePlane& support,
                                  OwnPixels own, float distance_scale) {
  constexpr double kLowestShare = 0.02;  // of the cluster's points, below its "lowest"
  ClusterInFrame cluster{points, support, own, distance_scale};
  cluster.centroid = Centroid(points.points());
  std::vector<float> heights;
  heights.reserve(points.points().size());
  for (const Eigen::Vector3f& p : points.points()) heights.push_back(support.SignedDistance(p));
  cluster.lowest_m = std::numeric_limits<float>::lowest();
  if (!heights.empty()) {
    const auto at = heights.begin() + static_cast<std::ptrdiff_t>(kLowestShare * heights.size());
    std::nth_element(heights.begin(), at, heights.end());
    cluster.lowest_m = *at;
  }
  return cluster;
}

// Turned about a pivot on the seen side, the model's seen surface leaves the cluster: it is
// slid back along the support until the two centroids meet. Only the surface the cluster could
// hold counts: inside the image (of an object cut by the image border the cluster holds only
// the part in it), not behind what the frame shows there (a view is the nearest rendered one,
// and of a large object it shows much the camera does not: the centroid of an upside-down
// bed's view lay 22 cm from that of the frame's bed), and above the cluster's lowest points
// (the segmentation leaves the support's noise band out of every cluster). As the slide moves
// what is compared, it is repeated a few times.
Eigen::Isometry3d FrameContext::CentredOver(int model, const ClusterInFrame& cluster,
                                            Eigen::Isometry3d start) const {
  constexpr int kSlides = 4;
  constexpr double kCloseEnoughM = 0.002;
  constexpr size_t kFewestCompared = 10;  // fewer: the whole surface, as nothing better is known
  const Eigen::Vector3d normal = cluster.support.normal.cast<double>();
  for (int slide = 0; slide < kSlides; ++slide) {
    const ModelView& view = SeenView(model, start);
    const std::vector<Eigen::Vector3f> surface =
        Transformed(view.points, (start * view.view_from_model.inverse()).cast<float>());
    std::vector<Eigen::Vector3f> compared;
    for (const Eigen::Vector3f& p : surface) {
      if (InImage(p) && cluster.support.SignedDistance(p) >= cluster.lowest_m)
        compared.push_back(p);
    }
    compared = UnoccludedInFrame(cloud_, compared, CheckFor(model, cluster));
    const bool enough = compared.size() >= kFewestCompared;
    Eigen::Vector3d shift = cluster.centroid - Centroid(enough ? compared : surface);
    shift -= shift.dot(normal) * normal;
    start.pretranslate(shift);
    if (!enough || shift.norm() < kCloseEnoughM) break;
  }
  return start;
}

const ModelMeasures* FrameContext::MeasuresOf(int model) const {
  const ModelMeasures* measures = models_[model].measures.get();
  return measures != nullptr && measures->probable_share == options_.set_down.probable_pose_share
             ? measures
             : nullptr;
}

const ModelShape& FrameContext::ShapeOf(int model) const {
  if (const ModelMeasures* measures = models_[model].measures.get()) return measures->shape;
  std::call_once(shaped_[model], [&] { shapes_[model] = MeasureShape(*models_[model].views); });
  return shapes_[model];
}

const std::vector<size_t>& FrameContext::SearchedPosesOf(int model) const {
  if (const ModelMeasures* measures = MeasuresOf(model)) return measures->searched_poses;
  std::call_once(poses_grouped_[model], [&] {
    searched_poses_[model] = PosesToSearch(models_[model], options_.set_down.probable_pose_share);
  });
  return searched_poses_[model];
}

std::pair<float, float> FrameContext::HeightsOver(
    const TablePlane& support, int model, const Eigen::Isometry3d& camera_from_object) const {
  float lowest = std::numeric_limits<float>::max();
  float highest = std::numeric_limits<float>::lowest();
  const Eigen::Isometry3f placed = camera_from_object.cast<float>();
  for (const Eigen::Vector3f& p : ShapeOf(model).samples) {
    const float height = support.SignedDistance(placed * p);
    lowest = std::min(lowest, height);
    highest = std::max(highest, height);
  }
  return {lowest, highest};
}

float FrameContext::LowestOver(const TablePlane& support, int model,
                               const Eigen::Isometry3d& camera_from_object) const {
  return HeightsOver(support, model, camera_from_object).first;
}

bool FrameContext::InImage(const Eigen::Vector3f& p) const {
  if (!in_frame_ || p.z() <= 0) return false;
  const CameraModel& camera = cloud_.camera;  // lens distortion ignored: a border test
  const double x = camera.fx_px * p.x() / p.z() + camera.cx_px,
               y = camera.fy_px * p.y() / p.z() + camera.cy_px;
  return x >= 0 && y >= 0 && x < camera.width_px && y < camera.height_px;
}

std::vector<Eigen::Vector3f> FrameContext::PointsInImage(const ModelView& view,
                                                         const Eigen::Isometry3f& camera_from_view,
                                                         size_t max_points) const {
  std::vector<Eigen::Vector3f> source = Subsample(view.points, max_points);
  if (!in_frame_) return source;
  std::vector<Eigen::Vector3f> inside;
  for (const Eigen::Vector3f& p : source) {
    if (InImage(camera_from_view * p)) inside.push_back(p);
  }
  if (2 * inside.size() < source.size()) inside.clear();
  return inside;
}

bool FrameContext::SeenWhole(const std::vector<Eigen::Vector3f>& surface) const {
  if (!in_frame_) return true;
  size_t inside = 0;
  for (const Eigen::Vector3f& p : surface) inside += InImage(p);
  return static_cast<double>(inside) >=
         options_.split.seen_whole_share * static_cast<double>(surface.size());
}

}  // namespace afford::recognition_internal
