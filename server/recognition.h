#pragma once
// One depth frame through the recognition pipeline (paper 000 §IV): decode and check, table
// plane and clusters, view-based recognition against the ready models, the stable pose each
// object rests in, and its affordances there — with, for each hidden one, the rotation that
// would make it available. Transport-free: the gRPC service, benchmarks and tests share it.

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "absl/status/statusor.h"
#include "core/affordances.h"
#include "core/depth_frame.h"
#include "core/scene_segmentation.h"
#include "core/view_recognition.h"
#include "server/model_records.h"
#include "server/view_catalog.h"
#include "storage/model_store.h"

namespace afford {

struct FrameRequest {
  EncodedDepthFrame frame;
  std::vector<std::string> models;  // empty: every model
  int max_objects = 0;              // 0: no limit
  ViewDescriptor descriptor = ViewDescriptor::kCvfh;
  int k_neighbours = 5;
  std::optional<std::chrono::steady_clock::time_point> deadline;
  std::function<bool()> cancelled;
  bool overlay = false;   // draw FrameResult::overlay_png
  std::string rgb_png;    // optional colour image of the frame, for the overlay
};

struct ObjectAffordanceResult {
  Affordance affordance = Affordance::kRollable;
  ResolvedAffordance value;
  // For a hidden affordance: the nearest stable pose where it is available, and the rotation
  // (camera frame) that turns the object from how it lies now into that pose.
  int target_stable_pose = -1;
  Eigen::Matrix3d reorientation = Eigen::Matrix3d::Identity();
  double reorientation_angle_rad = 0;
};

struct RecognizedModelObject {
  int64_t model_id = 0;
  std::string model;
  ObjectHypothesis hypothesis;
  int cluster_points = 0;
  TablePlane support;  // the surface it stands on (stable pose and affordances are judged on it)
  std::optional<int> stable_pose;
  std::vector<ObjectAffordanceResult> affordances;  // kAllAffordances order
};

struct FrameTimings {
  double decode_ms = 0, segment_ms = 0, recognize_ms = 0, affordances_ms = 0, total_ms = 0;
};

struct FrameResult {
  std::optional<TablePlane> plane;  // none found: no objects either
  int clusters = 0;
  std::vector<RecognizedModelObject> objects;
  std::vector<std::string> models_without_views;
  int64_t classifier_version = 0;  // whose predictions the affordances use; 0: none
  FrameTimings timings;
  std::string overlay_png;
};

// INVALID_ARGUMENT for a malformed frame or options (the message says what was expected),
// NOT_FOUND for an unknown model name, DEADLINE_EXCEEDED / CANCELLED when the request says so.
absl::StatusOr<FrameResult> RecognizeFrame(storage::ModelStore& store, const ViewCatalog& catalog,
                                           ModelRecords& records, const FrameRequest& request);

// The affordances of a model lying with `up_in_model` (the table normal in the model frame)
// in `stable_pose` (or none): states from the pose, hidden ones with their nearest available
// pose and the rotation there, expressed in the frame of `frame_from_model`.
std::vector<ObjectAffordanceResult> AffordancesInPose(const storage::ModelRecord& model,
                                                      const Eigen::Matrix3d& frame_from_model,
                                                      const Eigen::Vector3d& up_in_frame,
                                                      std::optional<int> stable_pose);

}  // namespace afford
