#include "core/parts/pose_refinement.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/geometry/nearest_points.h"
#include "core/recognition/icp.h"
#include "core/render/rasterizer.h"

namespace afford {
namespace {

struct VisibleSurface {
  std::vector<Eigen::Vector3f> points_in_object;
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // bounding box of the projection
  float z_min = 0, z_max = 0;
};

VisibleSurface RenderVisible(const TriangleMesh& mesh, const CameraModel& camera,
                             const Eigen::Isometry3d& camera_from_object, int max_points) {
  RenderBuffers buffers;
  buffers.Reset(camera.width_px, camera.height_px);
  RasterizeMesh(mesh, camera_from_object, camera, 0, buffers);
  VisibleSurface out;
  out.x0 = camera.width_px;
  out.y0 = camera.height_px;
  out.z_min = 1e9f;
  const Eigen::Isometry3f object_from_camera = camera_from_object.inverse().cast<float>();
  std::vector<Eigen::Vector3f> points;
  for (int y = 0; y < camera.height_px; ++y) {
    for (int x = 0; x < camera.width_px; ++x) {
      const float z = buffers.depth_m[buffers.Index(x, y)];
      if (z <= 0) continue;
      const Eigen::Vector3f p(static_cast<float>((x - camera.cx_px) / camera.fx_px) * z,
                              static_cast<float>((y - camera.cy_px) / camera.fy_px) * z, z);
      points.push_back(object_from_camera * p);
      out.x0 = std::min(out.x0, x);
      out.x1 = std::max(out.x1, x);
      out.y0 = std::min(out.y0, y);
      out.y1 = std::max(out.y1, y);
      out.z_min = std::min(out.z_min, z);
      out.z_max = std::max(out.z_max, z);
    }
  }
  out.points_in_object = Subsample(points, static_cast<size_t>(max_points));
  return out;
}

}  // namespace

RefinementFrame PrepareRefinementFrame(const DepthImage& depth, const CameraModel& camera,
                                       const PoseRefinementOptions& options) {
  RefinementFrame frame;
  frame.camera = camera;
  frame.cloud = BackProject(depth, camera);
  if (options.support_plane_band_m > 0) {
    absl::StatusOr<TablePlane> found = FindTablePlane(frame.cloud);
    if (found.ok()) frame.support_plane = *found;  // no table: nothing to leave out
  }
  return frame;
}

absl::StatusOr<PoseRefinement> RefineModelPose(const TriangleMesh& mesh, const DepthImage& depth,
                                               const CameraModel& camera,
                                               const Eigen::Isometry3d& initial,
                                               const PoseRefinementOptions& options) {
  return RefineModelPose(mesh, PrepareRefinementFrame(depth, camera, options), initial, options);
}

absl::StatusOr<PoseRefinement> RefineModelPose(const TriangleMesh& mesh,
                                               const RefinementFrame& frame,
                                               const Eigen::Isometry3d& initial,
                                               const PoseRefinementOptions& options) {
  const CameraModel& camera = frame.camera;
  const OrganizedCloud& cloud = frame.cloud;
  const std::optional<TablePlane>& plane = frame.support_plane;
  const CameraModel pinhole = camera;
  VisibleSurface visible = RenderVisible(mesh, pinhole, initial, options.max_model_points);
  if (visible.points_in_object.size() < 10) {
    return absl::InvalidArgumentError(
        "the model at the initial pose is not in view (behind the camera or outside the frame); "
        "place it near its object first");
  }
  // The frame's points in a window around the model's projection and depth range.
  const int m = options.window_margin_px;
  const float z_margin = options.stages_m.empty() ? 0.05f : 2 * options.stages_m.front() + 0.02f;
  std::vector<Eigen::Vector3f> scene;
  for (int y = std::max(0, visible.y0 - m); y <= std::min(camera.height_px - 1, visible.y1 + m);
       ++y) {
    for (int x = std::max(0, visible.x0 - m); x <= std::min(camera.width_px - 1, visible.x1 + m);
         ++x) {
      const Eigen::Vector3f& p = cloud.At(x, y);
      if (!std::isfinite(p.z())) continue;
      if (p.z() < visible.z_min - z_margin || p.z() > visible.z_max + z_margin) continue;
      if (plane && std::abs(plane->SignedDistance(p)) < options.support_plane_band_m) continue;
      scene.push_back(p);
    }
  }
  if (scene.size() < 10) {
    return absl::FailedPreconditionError(
        "the frame has no depth around the model's projection at the initial pose");
  }
  PoseRefinement result;
  result.scene_points = static_cast<int>(scene.size());
  const NearestPoints target(std::move(scene));
  Eigen::Isometry3f pose = initial.cast<float>();
  bool converged = true;
  for (size_t stage = 0; stage < options.stages_m.size(); ++stage) {
    if (stage > 0) {
      visible = RenderVisible(mesh, pinhole, pose.cast<double>(), options.max_model_points);
      if (visible.points_in_object.size() < 10) break;
    }
    IcpOptions icp;
    icp.iterations = options.iterations_per_stage;
    icp.max_distance_m = options.stages_m[stage];
    const IcpResult step = AlignIcp(visible.points_in_object, target, pose, icp);
    pose = step.target_from_source;
    converged = step.converged;
  }
  result.camera_from_object = pose.cast<double>();
  result.converged = converged;
  result.model_points = static_cast<int>(visible.points_in_object.size());
  const float inlier_sq = static_cast<float>(options.inlier_m * options.inlier_m);
  double sum_sq = 0;
  int inliers = 0;
  for (const Eigen::Vector3f& p : visible.points_in_object) {
    float sq = 0;
    if (target.Nearest(pose * p, inlier_sq, &sq) >= 0) {
      sum_sq += sq;
      ++inliers;
    }
  }
  result.fitness = visible.points_in_object.empty()
                       ? 0.0
                       : static_cast<double>(inliers) / visible.points_in_object.size();
  result.rmse_m = inliers > 0 ? std::sqrt(sum_sq / inliers) : 0.0;
  return result;
}

}  // namespace afford
