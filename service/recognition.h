#pragma once
// One depth frame through the recognition pipeline (paper 000 §IV): decode and check, table
// plane and clusters, view-based recognition against the ready models, the stable pose each
// object rests in, and its affordances there — with, for each hidden one, the rotation that
// would make it available. Transport-free: the gRPC service, benchmarks and tests share it.

#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/affordance/affordances.h"
#include "core/affordance/reorientation.h"
#include "core/frames/depth_frame.h"
#include "core/geometry/oriented_box.h"
#include "core/recognition/colour_check.h"
#include "core/recognition/frame_recognition.h"
#include "core/recognition/segmentation.h"
#include "service/model_records.h"
#include "service/view_catalog.h"
#include "storage/model_store.h"

namespace afford {

// An answer must be more likely right than wrong to be given by name.
inline constexpr double kDefaultMinConfidence = 0.5;
// An answer whose model has colours must have them on at least half of the surface seen.
inline constexpr double kDefaultMinColourAgreement = 0.5;

// The bounds a request sets on the answers it is given by name.
struct AnswerBounds {
  double min_confidence = kDefaultMinConfidence;
  double min_colour_agreement = kDefaultMinColourAgreement;
};

struct FrameRequest {
  EncodedDepthFrame frame;
  std::vector<std::string> models;  // empty: every model
  int max_objects = 0;              // 0: no limit
  ViewDescriptor descriptor = ViewDescriptor::kCvfh;
  int k_neighbours = 5;
  std::optional<std::chrono::steady_clock::time_point> deadline;
  std::function<bool()> cancelled;
  // Answers less likely right than this (RecognizedModelObject::confidence) are returned as
  // unknown objects instead.
  double min_confidence = kDefaultMinConfidence;
  // Where `rgb_png` is given and a model's mesh has colours: answers whose colours agree on
  // less of the surface seen (core/recognition/colour_check.h) are returned as unknown objects
  // instead; 0 turns the check off.
  double min_colour_agreement = kDefaultMinColourAgreement;
  // Stacks of objects as wide as each other tried too (StackingOptions::by_size).
  bool stacks_without_step = false;
  // Clusters no answer is likely right for cut at their concave creases (SplitOptions).
  bool convex_parts = true;
  bool overlay = false;  // draw FrameResult::overlay_png
  std::string rgb_png;   // optional colour image of the frame (registered to the depth)
};

// Another model tried on the same cluster, and why it was not the answer (for a user asking
// why a visible object came back as another or as none).
struct OtherFit {
  std::string model;
  double score = 0, model_support = 0, cluster_explained = 0;  // as ObjectHypothesis's
  std::string reason;
};

struct RecognizedModelObject {
  int64_t model_id = 0;
  std::string model;
  ObjectHypothesis hypothesis;
  ConfidenceFeatures evidence;  // what `confidence` was computed from
  double confidence = 0;        // the probability that the model and its stable pose are right
  int cluster_points = 0;
  TablePlane support;  // the surface it stands on (stable pose and affordances are judged on it)
  std::optional<int> stable_pose;
  std::vector<ObjectAffordanceResult> affordances;  // kAllAffordances order
  std::vector<OtherFit> other_fits;                 // best first (ObjectHypothesis::rivals)
  // The frame's colours against the model's, where the request has a colour image and the
  // model's mesh colours.
  std::optional<ColourAgreement> colour;
};

// A cluster above a support that no model explains: what a robot should treat as an obstacle,
// or grasp with care, knowing only its shape.
struct UnknownObject {
  int cluster = -1;         // the segmentation's
  std::vector<int> pixels;  // row-major indices of its depth pixels
  OrientedBox box;          // of its points, camera frame, one axis along the support's up
  TablePlane support;
  double height_m = 0;  // of its highest point above the support
  int x_min_px = 0, y_min_px = 0, x_max_px = 0, y_max_px = 0;  // its pixels' bounding box
  std::string resembled_model;       // the model that fitted it best, none when no model came close
  double resembled_score = 0;        // that fit's verification score
  double resembled_confidence = 0;   // and its confidence (0 when it was refused outright)
  std::string reason;                // why no model was named, in words
  std::vector<OtherFit> other_fits;  // other models tried on it, best first
  std::optional<ColourAgreement> resembled_colour;  // where measured (RecognizedModelObject)
  // The probability that each affordance is available as it stands, from its observed shape
  // (core/affordance/observed_shape.h); -1 where there is no estimate.
  std::array<double, kAffordanceCount> available_probability{-1, -1, -1, -1, -1, -1};
};

struct FrameTimings {
  double decode_ms = 0, segment_ms = 0, recognize_ms = 0, affordances_ms = 0, total_ms = 0;
};

struct FrameResult {
  std::optional<TablePlane> plane;  // none found: no objects either
  int clusters = 0;
  std::vector<RecognizedModelObject> objects;
  std::vector<UnknownObject> unknown_objects;  // largest first
  double depth_noise_at_1m = 0;                // SceneSegmentation::depth_noise_at_1m
  std::vector<std::string> models_without_views;
  int64_t classifier_version = 0;  // whose predictions the affordances use; 0: none
  FrameTimings timings;
  std::string overlay_png;
};

// INVALID_ARGUMENT for a malformed frame or options (the message says what was expected),
// NOT_FOUND for an unknown model name, DEADLINE_EXCEEDED / CANCELLED when the request says so.
absl::StatusOr<FrameResult> RecognizeFrame(storage::ModelStore& store, const ViewCatalog& catalog,
                                           ModelRecords& records, const FrameRequest& request);

// The unknown object that `cluster` (or a part of it) is, with the best hypothesis tried on it
// (if any) and why it was refused (kUnsure: its confidence was below `bounds.min_confidence`;
// kColourDisagrees: `colour`, its colour check, below `bounds.min_colour_agreement`), and the other
// models tried. `model_names`: of the models recognition was given, by index. `pixels`: the
// object's (row-major), the whole cluster's or a part of it.
UnknownObject DescribeUnknown(const OrganizedCloud& cloud, const SceneSegmentation& segmentation,
                              int cluster, std::vector<int> pixels, const ClusterOutcome& outcome,
                              const std::vector<std::string>& model_names,
                              const AcceptanceOptions& acceptance, bool no_models,
                              const AnswerBounds& bounds = {},
                              std::optional<ColourAgreement> colour = std::nullopt);

// AffordancesInPose (core/affordance/reorientation.h) of a stored model: its labels, the
// serving version's predictions and its stable poses.
std::vector<ObjectAffordanceResult> AffordancesInPose(const storage::ModelRecord& model,
                                                      const Eigen::Matrix3d& frame_from_model,
                                                      const Eigen::Vector3d& up_in_frame,
                                                      std::optional<int> stable_pose);

}  // namespace afford
