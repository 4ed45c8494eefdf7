#pragma once
// Semi-automatic annotation of a recorded RGB-D sequence (paper 001 §4), one frame at a time:
// the objects' poses in the first frame (optionally refined by ICP), the camera's motion to
// each later frame from the ArUco markers seen in both, and each frame's part-label image
// from those poses. Transport-free: the gRPC stream and tests share it.

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/frames/depth_frame.h"
#include "core/parts/aruco_motion.h"
#include "core/parts/pose_refinement.h"
#include "core/render/label_render.h"
#include "service/label_images.h"
#include "service/model_meshes.h"

namespace afford {

struct AnnotationConfig {
  std::vector<PosedModelName> objects;  // camera_from_object in the first frame
  MarkerOptions markers;
  MotionAverage motion = MotionAverage::kJointPnp;
  bool refine_first_frame = false;
  bool image_only_markers = false;
  LabelRenderMode mode = LabelRenderMode::kRasterize;
  // ICP each object's pose on every later frame too (the paper's optional correction); the
  // refined pose is kept where its fitness beats the pose from the motion alone.
  bool refine_every_frame = false;
};

struct AnnotatedFrame {
  std::optional<CameraMotion> motion;  // none: no marker of the first frame seen
  std::string problem;                 // why not
  int markers_seen = 0;
  std::vector<PosedModelName> objects;  // in this frame's camera
  LabelImagePngs labels;
  std::vector<PoseRefinement> refinements;  // first frame, with refine_first_frame
  int objects_refined = 0;                  // later frames, with refine_every_frame
};

class SequenceAnnotator {
 public:
  // Takes the first frame. INVALID_ARGUMENT for a malformed frame or colour image, an unknown
  // dictionary, no objects; NOT_FOUND for an unknown model; FAILED_PRECONDITION when the
  // first frame shows no marker (nothing to follow the camera by).
  static absl::StatusOr<SequenceAnnotator> Start(ModelMeshes& meshes, AnnotationConfig config,
                                                 const EncodedDepthFrame& frame,
                                                 const std::string& rgb_png, AnnotatedFrame* first);

  // A later frame. INVALID_ARGUMENT for a malformed frame or one whose size or intrinsics
  // differ from the first's; a frame without common markers is a result (`motion` empty).
  absl::StatusOr<AnnotatedFrame> Next(const EncodedDepthFrame& frame, const std::string& rgb_png);

 private:
  SequenceAnnotator(ModelMeshes& meshes, AnnotationConfig config)
      : meshes_(&meshes), config_(std::move(config)) {}
  absl::StatusOr<std::vector<MarkerPose>> Markers(const EncodedDepthFrame& frame,
                                                  const std::string& rgb_png,
                                                  DepthImage* depth) const;
  absl::Status Render(const CameraModel& camera, AnnotatedFrame& out) const;

  ModelMeshes* meshes_;
  AnnotationConfig config_;
  // Each object's mesh, looked up once for the whole sequence (config_.objects order).
  std::vector<std::shared_ptr<const StoredMesh>> object_meshes_;
  CameraModel camera_;
  std::vector<MarkerPose> first_markers_;
};

}  // namespace afford
