#pragma once
// Refining a rough 6DoF pose of a model on a depth frame by ICP (paper 001 §4.2: "move the
// model near the object, then ICP"). The model's surface as the camera would see it at the
// current pose is aligned to the frame's points around it, coarse to fine, re-rendering the
// visible surface between stages (what is visible changes as the pose does).

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/mesh.h"
#include "core/recognition/segmentation.h"

namespace afford {

struct PoseRefinementOptions {
  // Correspondence distance per stage: start wide enough for the rough pose, end tight. No
  // stages: the initial pose is only scored (fitness, rmse).
  std::vector<float> stages_m = {0.025f, 0.012f, 0.006f, 0.004f};
  int iterations_per_stage = 50;
  int max_model_points = 3000;
  int window_margin_px = 40;  // frame pixels this far around the model's projection are used
  double inlier_m = 0.005;    // for fitness and rmse
  // Frame points this close to the dominant plane (the table) are left out: a flat tool's
  // top lies within the first stages' reach of the table and ICP would slide onto it. 0: keep.
  double support_plane_band_m = 0.005;
};

// A frame made ready for refining any number of models on it: its points and, unless the
// options keep the table, its dominant plane. Built once per frame (back-projection and the
// plane fit cost more than one refinement).
struct RefinementFrame {
  CameraModel camera;
  OrganizedCloud cloud;
  std::optional<TablePlane> support_plane;  // none: no table found, or the band is 0
};
RefinementFrame PrepareRefinementFrame(const DepthImage& depth, const CameraModel& camera,
                                       const PoseRefinementOptions& options = {});

struct PoseRefinement {
  Eigen::Isometry3d camera_from_object = Eigen::Isometry3d::Identity();
  double fitness = 0;  // share of the model's visible points with a frame point within inlier_m
  double rmse_m = 0;   // of those points
  bool converged = false;
  int model_points = 0;  // visible model points used
  int scene_points = 0;  // frame points around the model
};

// INVALID_ARGUMENT when the model at `initial` is not in front of the camera or projects
// outside the frame; FAILED_PRECONDITION when the frame has no depth around it.
absl::StatusOr<PoseRefinement> RefineModelPose(const TriangleMesh& mesh,
                                               const RefinementFrame& frame,
                                               const Eigen::Isometry3d& initial,
                                               const PoseRefinementOptions& options = {});
// The same for one model: prepares the frame, then refines.
absl::StatusOr<PoseRefinement> RefineModelPose(const TriangleMesh& mesh, const DepthImage& depth,
                                               const CameraModel& camera,
                                               const Eigen::Isometry3d& initial,
                                               const PoseRefinementOptions& options = {});

}  // namespace afford
