#include "service/annotation.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace afford {
absl::StatusOr<std::vector<MarkerPose>> SequenceAnnotator::Markers(const EncodedDepthFrame& frame,
                                                                   const std::string& rgb_png,
                                                                   DepthImage* depth) const {
  ASSIGN_OR_RETURN(*depth, DecodeDepthFrame(frame));
  if (rgb_png.empty()) {
    return absl::InvalidArgumentError(
        "annotation needs the colour image of every frame (DepthFrame.rgb_png): the markers are "
        "found in it");
  }
  ASSIGN_OR_RETURN(std::vector<MarkerPose> markers,
                   DetectMarkers(rgb_png, frame.camera, config_.markers));
  if (!config_.image_only_markers) {
    RefineMarkersWithDepth(*depth, frame.camera, config_.markers.marker_length_m, markers);
  }
  return markers;
}

absl::Status SequenceAnnotator::Render(const CameraModel& camera, AnnotatedFrame& out) const {
  std::vector<LabelledModel> models;
  for (size_t i = 0; i < out.objects.size(); ++i) {
    models.push_back({&object_meshes_[i]->mesh, &object_meshes_[i]->part_labels,
                      out.objects[i].camera_from_object});
  }
  ASSIGN_OR_RETURN(out.labels, RenderLabelPngs(models, camera, config_.mode));
  return absl::OkStatus();
}

absl::StatusOr<SequenceAnnotator> SequenceAnnotator::Start(ModelMeshes& meshes,
                                                           AnnotationConfig config,
                                                           const EncodedDepthFrame& frame,
                                                           const std::string& rgb_png,
                                                           AnnotatedFrame* first) {
  if (config.objects.empty()) {
    return absl::InvalidArgumentError(
        "annotation setup has no objects; give each object's model and first-frame pose");
  }
  SequenceAnnotator annotator(meshes, std::move(config));
  annotator.camera_ = frame.camera;
  DepthImage depth;
  ASSIGN_OR_RETURN(annotator.first_markers_, annotator.Markers(frame, rgb_png, &depth));
  if (annotator.first_markers_.empty()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the first frame shows no marker of ", annotator.config_.markers.dictionary,
        ": the camera's motion cannot be followed (check the dictionary and that the markers "
        "are in view)"));
  }
  AnnotatedFrame out;
  out.markers_seen = static_cast<int>(annotator.first_markers_.size());
  CameraMotion identity;
  for (const MarkerPose& m : annotator.first_markers_) identity.markers_used.push_back(m.id);
  out.motion = identity;
  for (const PosedModelName& object : annotator.config_.objects) {
    ASSIGN_OR_RETURN(std::shared_ptr<const StoredMesh> mesh, meshes.Get(object.model));
    annotator.object_meshes_.push_back(std::move(mesh));
  }
  if (annotator.config_.refine_first_frame) {
    const RefinementFrame prepared = PrepareRefinementFrame(depth, frame.camera);
    for (size_t i = 0; i < annotator.config_.objects.size(); ++i) {
      PosedModelName& object = annotator.config_.objects[i];
      ASSIGN_OR_RETURN(
          PoseRefinement refined,
          RefineModelPose(annotator.object_meshes_[i]->mesh, prepared, object.camera_from_object));
      object.camera_from_object = refined.camera_from_object;
      out.refinements.push_back(refined);
    }
  }
  out.objects = annotator.config_.objects;
  RETURN_IF_ERROR(annotator.Render(frame.camera, out));
  *first = std::move(out);
  return annotator;
}

absl::StatusOr<AnnotatedFrame> SequenceAnnotator::Next(const EncodedDepthFrame& frame,
                                                       const std::string& rgb_png) {
  const CameraModel& c = frame.camera;
  if (c.width_px != camera_.width_px || c.height_px != camera_.height_px ||
      c.fx_px != camera_.fx_px || c.fy_px != camera_.fy_px || c.cx_px != camera_.cx_px ||
      c.cy_px != camera_.cy_px) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame is ", c.width_px, "x", c.height_px, " with fx ", c.fx_px,
                     "; a sequence keeps the first frame's camera (", camera_.width_px, "x",
                     camera_.height_px, ", fx ", camera_.fx_px, ")"));
  }
  DepthImage depth;
  ASSIGN_OR_RETURN(const std::vector<MarkerPose> markers, Markers(frame, rgb_png, &depth));
  AnnotatedFrame out;
  out.markers_seen = static_cast<int>(markers.size());
  absl::StatusOr<CameraMotion> motion = EstimateCameraMotion(
      first_markers_, markers, camera_, config_.markers.marker_length_m, config_.motion);
  if (absl::IsFailedPrecondition(motion.status())) {
    out.problem = std::string(motion.status().message());
    return out;
  }
  if (!motion.ok()) return motion.status();
  const Eigen::Isometry3d current_from_first = motion->first_from_current.inverse();
  out.motion = *std::move(motion);
  for (const PosedModelName& object : config_.objects) {
    out.objects.push_back({object.model, current_from_first * object.camera_from_object});
  }
  if (config_.refine_every_frame) {
    // Fitness of the motion's pose: zero ICP stages score it where it stands.
    PoseRefinementOptions score_only;
    score_only.stages_m.clear();
    const RefinementFrame prepared = PrepareRefinementFrame(depth, camera_);
    for (size_t i = 0; i < out.objects.size(); ++i) {
      PosedModelName& object = out.objects[i];
      const TriangleMesh& mesh = object_meshes_[i]->mesh;
      const absl::StatusOr<PoseRefinement> before =
          RefineModelPose(mesh, prepared, object.camera_from_object, score_only);
      if (!before.ok()) continue;  // out of view here: nothing to refine against
      const absl::StatusOr<PoseRefinement> after =
          RefineModelPose(mesh, prepared, object.camera_from_object);
      if (after.ok() && after->fitness > before->fitness) {
        object.camera_from_object = after->camera_from_object;
        ++out.objects_refined;
      }
    }
  }
  RETURN_IF_ERROR(Render(camera_, out));
  return out;
}

}  // namespace afford
