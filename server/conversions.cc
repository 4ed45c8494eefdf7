#include "server/conversions.h"

#include <nlohmann/json.hpp>

#include "core/affordance/affordances.h"
#include "core/affordance/computed_evidence.h"
#include "core/base/status_macros.h"
#include "core/geometry/part_labels.h"
#include "service/affordance_state.h"

namespace afford {
namespace {

void SetVec3(const Eigen::Vector3d& v, affordance::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

affordance::v1::AffordanceState ToProto(AffordanceState state) {
  switch (state) {
    case AffordanceState::kAvailable:
      return affordance::v1::AVAILABLE;
    case AffordanceState::kHidden:
      return affordance::v1::HIDDEN;
    case AffordanceState::kAbsent:
      return affordance::v1::ABSENT;
  }
  return affordance::v1::STATE_UNSPECIFIED;
}

affordance::v1::AffordanceSource ToProto(AffordanceSource source) {
  switch (source) {
    case AffordanceSource::kLabel:
      return affordance::v1::LABEL;
    case AffordanceSource::kPredicted:
      return affordance::v1::PREDICTED;
    case AffordanceSource::kComputed:
      return affordance::v1::COMPUTED;
  }
  return affordance::v1::SOURCE_UNSPECIFIED;
}

affordance::v1::Affordance ToProtoAffordance(Affordance a) {
  return static_cast<affordance::v1::Affordance>(static_cast<int>(a) + 1);
}

affordance::v1::JobState JobStateToProto(const std::string& state) {
  if (state == "queued") return affordance::v1::QUEUED;
  if (state == "running") return affordance::v1::RUNNING;
  if (state == "succeeded") return affordance::v1::SUCCEEDED;
  if (state == "failed") return affordance::v1::FAILED;
  if (state == "cancelled") return affordance::v1::CANCELLED;
  return affordance::v1::JOB_STATE_UNSPECIFIED;
}

void SetAffordanceValue(Affordance affordance, const ResolvedAffordance& value,
                        affordance::v1::AffordanceValue* out) {
  out->set_affordance(ToProtoAffordance(affordance));
  out->set_state(ToProto(value.state));
  out->set_source(ToProto(value.source));
  out->set_confidence(value.confidence);
  if (value.computed_state) out->set_computed_state(ToProto(*value.computed_state));
  if (value.computed_confidence) out->set_computed_confidence(*value.computed_confidence);
  if (value.predicted_state) out->set_predicted_state(ToProto(*value.predicted_state));
  if (value.predicted_confidence) out->set_predicted_confidence(*value.predicted_confidence);
}

void SetPlane(const TablePlane& plane, affordance::v1::Plane* out) {
  SetVec3(plane.normal.cast<double>(), out->mutable_normal());
  out->set_offset_m(plane.offset_m);
}

void SetOtherFit(const OtherFit& fit, affordance::v1::OtherFit* out) {
  out->set_model(fit.model);
  out->set_score(fit.score);
  out->set_model_support(fit.model_support);
  out->set_cluster_explained(fit.cluster_explained);
  out->set_reason(fit.reason);
}

void SetColourCheck(const std::optional<ColourAgreement>& colour,
                    affordance::v1::ColourCheck* out) {
  if (!colour) return;
  out->set_pixels_compared(colour->compared);
  out->set_agreement(colour->share());
}

}  // namespace

absl::StatusOr<PartLabelSource> FromProto(const affordance::v1::PartLabelImport& import) {
  PartLabelSource source;
  switch (import.source_case()) {
    case affordance::v1::PartLabelImport::kPlyProperty:
      source.kind = PartLabelSource::Kind::kPlyProperty;
      source.ply_property = import.ply_property();
      if (source.ply_property.empty()) {
        return absl::InvalidArgumentError("part_labels.ply_property names no property");
      }
      break;
    case affordance::v1::PartLabelImport::kVertexColours:
      source.kind = PartLabelSource::Kind::kVertexColours;
      if (import.vertex_colours().has_tolerance()) {
        source.colour_tolerance = import.vertex_colours().tolerance();
      }
      break;
    case affordance::v1::PartLabelImport::kLabelFile:
      source.kind = PartLabelSource::Kind::kLabelFile;
      source.label_file = import.label_file();
      break;
    case affordance::v1::PartLabelImport::SOURCE_NOT_SET:
      break;
  }
  return source;
}

void SetTransform(const Eigen::Matrix4d& m, affordance::v1::Transform* out) {
  out->clear_m();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out->add_m(m(r, c));
  }
}

absl::StatusOr<Eigen::Isometry3d> RigidFromProto(const affordance::v1::Transform& t,
                                                 const std::string& what) {
  if (t.m_size() != 16) {
    return absl::InvalidArgumentError(absl::StrCat(
        what, " has ", t.m_size(), " values; expected 16 (a 4x4 row-major rigid transform)"));
  }
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = t.m(i);
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double orthogonality = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm();
  if (!m.allFinite() || orthogonality > 1e-3 || r.determinant() < 0 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    return absl::InvalidArgumentError(
        absl::StrCat(what,
                     " is not a rigid transform: expected a rotation (orthonormal, determinant +1) "
                     "and translation with last row 0 0 0 1"));
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(r).normalized().toRotationMatrix();
  out.translation() = m.topRightCorner<3, 1>();
  return out;
}

absl::StatusOr<LabelImageRequest> FromProto(const affordance::v1::RenderLabelsRequest& request) {
  LabelImageRequest out;
  out.camera.fx_px = request.intrinsics().fx_px();
  out.camera.fy_px = request.intrinsics().fy_px();
  out.camera.cx_px = request.intrinsics().cx_px();
  out.camera.cy_px = request.intrinsics().cy_px();
  out.camera.width_px = request.width_px();
  out.camera.height_px = request.height_px();
  switch (request.mode()) {
    case affordance::v1::LABEL_RENDER_MODE_UNSPECIFIED:
    case affordance::v1::RASTERIZE:
      out.mode = LabelRenderMode::kRasterize;
      break;
    case affordance::v1::POINT_PROJECTION:
      out.mode = LabelRenderMode::kPointProjection;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat("label render mode ",
                                                     static_cast<int>(request.mode()),
                                                     " is neither RASTERIZE nor POINT_PROJECTION"));
  }
  for (int i = 0; i < request.models_size(); ++i) {
    const affordance::v1::PosedModel& m = request.models(i);
    PosedModelName posed;
    posed.model = m.model();
    ASSIGN_OR_RETURN(
        posed.camera_from_object,
        RigidFromProto(m.camera_from_object(), absl::StrCat("models[", i, "].camera_from_object")));
    out.models.push_back(std::move(posed));
  }
  return out;
}

absl::StatusOr<AnnotationConfig> FromProto(const affordance::v1::AnnotationSetup& setup) {
  AnnotationConfig config;
  for (int i = 0; i < setup.objects_size(); ++i) {
    PosedModelName posed;
    posed.model = setup.objects(i).model();
    ASSIGN_OR_RETURN(posed.camera_from_object,
                     RigidFromProto(setup.objects(i).camera_from_object(),
                                    absl::StrCat("setup.objects[", i, "].camera_from_object")));
    config.objects.push_back(std::move(posed));
  }
  if (!setup.marker_dictionary().empty()) config.markers.dictionary = setup.marker_dictionary();
  if (!(setup.marker_length_m() > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "setup.marker_length_m must be the printed markers' side in metres (> 0); got ",
        setup.marker_length_m()));
  }
  RETURN_IF_ERROR(MarkerDictionaryId(config.markers.dictionary).status());
  config.markers.marker_length_m = setup.marker_length_m();
  switch (setup.motion()) {
    case affordance::v1::CAMERA_MOTION_METHOD_UNSPECIFIED:
    case affordance::v1::JOINT_PNP:
      config.motion = MotionAverage::kJointPnp;
      break;
    case affordance::v1::ROTATION_MEAN:
      config.motion = MotionAverage::kRotationMean;
      break;
    case affordance::v1::PAPER_EULER:
      config.motion = MotionAverage::kPaperEuler;
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("camera motion method ", static_cast<int>(setup.motion()),
                       " is not JOINT_PNP, ROTATION_MEAN or PAPER_EULER"));
  }
  config.refine_first_frame = setup.refine_first_frame();
  config.image_only_markers = setup.image_only_markers();
  config.refine_every_frame = setup.refine_every_frame();
  config.mode = setup.mode() == affordance::v1::POINT_PROJECTION ? LabelRenderMode::kPointProjection
                                                                 : LabelRenderMode::kRasterize;
  return config;
}

void ToProto(const PoseRefinement& refined, affordance::v1::RefinePoseResponse* response) {
  SetTransform(refined.camera_from_object.matrix(), response->mutable_camera_from_object());
  response->set_fitness(refined.fitness);
  response->set_rmse_m(refined.rmse_m);
  response->set_converged(refined.converged);
  response->set_model_points(refined.model_points);
  response->set_scene_points(refined.scene_points);
}

void ToProto(const AnnotatedFrame& frame, affordance::v1::AnnotateFrameResponse* response) {
  response->set_camera_found(frame.motion.has_value());
  response->set_problem(frame.problem);
  response->set_markers_seen(frame.markers_seen);
  response->set_objects_refined(frame.objects_refined);
  if (frame.motion) {
    SetTransform(frame.motion->first_from_current.matrix(), response->mutable_first_from_current());
    for (int id : frame.motion->markers_used) response->add_markers_used(id);
    for (int id : frame.motion->markers_rejected) response->add_markers_rejected(id);
    response->set_marker_spread_deg(frame.motion->spread_deg);
  }
  for (const PosedModelName& o : frame.objects) {
    affordance::v1::PosedModel* posed = response->add_objects();
    posed->set_model(o.model);
    SetTransform(o.camera_from_object.matrix(), posed->mutable_camera_from_object());
  }
  response->set_palette_png(frame.labels.palette_png);
  response->set_index_png(frame.labels.index_png);
  for (const PoseRefinement& r : frame.refinements)
    ToProto(r, response->add_first_frame_refinement());
}

absl::StatusOr<EncodedDepthFrame> FromProto(const affordance::v1::DepthFrame& f) {
  EncodedDepthFrame out;
  switch (f.encoding()) {
    case affordance::v1::DEPTH_16UC1:
      out.encoding = DepthEncoding::k16UC1;
      break;
    case affordance::v1::DEPTH_32FC1:
      out.encoding = DepthEncoding::k32FC1;
      break;
    case affordance::v1::DEPTH_PNG16:
      out.encoding = DepthEncoding::kPng16;
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("depth encoding ", static_cast<int>(f.encoding()),
                       " is not one of DEPTH_16UC1, DEPTH_32FC1, DEPTH_PNG16"));
  }
  out.camera.width_px = f.width_px();
  out.camera.height_px = f.height_px();
  out.camera.fx_px = f.intrinsics().fx_px();
  out.camera.fy_px = f.intrinsics().fy_px();
  out.camera.cx_px = f.intrinsics().cx_px();
  out.camera.cy_px = f.intrinsics().cy_px();
  out.camera.distortion.assign(f.intrinsics().distortion().begin(),
                               f.intrinsics().distortion().end());
  out.depth_units_per_m = f.depth_units_per_m() == 0 ? 1000 : f.depth_units_per_m();
  out.data = f.data();
  return out;
}

absl::StatusOr<FrameRequest> FromProto(const affordance::v1::RecognizeRequest& request) {
  if (!request.has_frame()) {
    return absl::InvalidArgumentError(
        "RecognizeRequest has no frame; expected a depth frame "
        "with its size, encoding, intrinsics and data");
  }
  const affordance::v1::DepthFrame& f = request.frame();
  FrameRequest out;
  ASSIGN_OR_RETURN(out.frame, FromProto(f));
  const affordance::v1::RecognizeOptions& o = request.options();
  out.models.assign(o.models().begin(), o.models().end());
  out.max_objects = o.max_objects();
  absl::StatusOr<ViewDescriptor> descriptor = ParseViewDescriptor(o.view_descriptor());
  if (!descriptor.ok()) return descriptor.status();
  out.descriptor = *descriptor;
  out.k_neighbours = o.k_neighbours() == 0 ? 5 : o.k_neighbours();
  if (o.has_min_confidence()) out.min_confidence = o.min_confidence();
  if (o.has_min_colour_agreement()) out.min_colour_agreement = o.min_colour_agreement();
  out.stacks_without_step = o.stacks_without_step();
  if (o.has_convex_parts()) out.convex_parts = o.convex_parts();
  out.overlay = o.return_overlay();
  out.rgb_png = f.rgb_png();
  return out;
}

void ToProto(const FrameResult& result, affordance::v1::RecognizeResponse* response) {
  if (result.plane) SetPlane(*result.plane, response->mutable_support_plane());
  response->set_clusters(result.clusters);
  response->set_depth_noise_at_1m_m(result.depth_noise_at_1m);
  response->set_classifier_version(result.classifier_version);
  for (const std::string& name : result.models_without_views)
    response->add_models_without_views(name);
  for (const RecognizedModelObject& o : result.objects) {
    affordance::v1::RecognizedObject* out = response->add_objects();
    out->set_model(o.model);
    out->set_model_id(o.model_id);
    out->set_score(o.hypothesis.score);
    out->set_rmse_m(o.hypothesis.rmse_m);
    out->set_model_support(o.hypothesis.model_support);
    out->set_cluster_explained(o.hypothesis.cluster_explained);
    out->set_confidence(o.confidence);
    out->mutable_evidence()->set_score_margin(o.evidence.score_margin);
    out->mutable_evidence()->set_rmse_to_noise(o.evidence.rmse_to_noise);
    out->mutable_evidence()->set_extents_mismatch(o.evidence.extents_mismatch);
    out->set_fitted_scale(o.hypothesis.fitted_scale);
    out->set_cluster_points(o.cluster_points);
    for (const OtherFit& fit : o.other_fits) SetOtherFit(fit, out->add_other_fits());
    if (o.colour) SetColourCheck(o.colour, out->mutable_colour());
    SetPlane(o.support, out->mutable_support_plane());
    SetTransform(o.hypothesis.camera_from_object.matrix(), out->mutable_camera_from_object());
    out->set_has_stable_pose(o.stable_pose.has_value());
    out->set_stable_pose(o.stable_pose.value_or(-1));
    for (const ObjectAffordanceResult& a : o.affordances) {
      affordance::v1::ObjectAffordance* oa = out->add_affordances();
      SetAffordanceValue(a.affordance, a.value, oa->mutable_value());
      oa->set_target_stable_pose(a.target_stable_pose);
      if (a.target_stable_pose >= 0) {
        Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
        m.topLeftCorner<3, 3>() = a.reorientation;
        SetTransform(m, oa->mutable_reorientation());
        oa->set_reorientation_angle_rad(a.reorientation_angle_rad);
      }
    }
  }
  for (const UnknownObject& u : result.unknown_objects) {
    affordance::v1::UnknownObject* out = response->add_unknown_objects();
    SetVec3(u.box.centre, out->mutable_box()->mutable_centre());
    for (const Eigen::Vector3d& axis : u.box.axes) SetVec3(axis, out->mutable_box()->add_axes());
    SetVec3(u.box.extents_m, out->mutable_box()->mutable_extents_m());
    SetPlane(u.support, out->mutable_support_plane());
    out->set_height_m(u.height_m);
    out->mutable_pixel_box()->set_x_min(u.x_min_px);
    out->mutable_pixel_box()->set_y_min(u.y_min_px);
    out->mutable_pixel_box()->set_x_max(u.x_max_px);
    out->mutable_pixel_box()->set_y_max(u.y_max_px);
    out->set_cluster_points(static_cast<int32_t>(u.pixels.size()));
    out->set_resembled_model(u.resembled_model);
    out->set_resembled_score(u.resembled_score);
    out->set_resembled_confidence(u.resembled_confidence);
    for (const OtherFit& fit : u.other_fits) SetOtherFit(fit, out->add_other_fits());
    if (u.resembled_colour) SetColourCheck(u.resembled_colour, out->mutable_resembled_colour());
    out->set_reason(u.reason);
    for (Affordance a : kAllAffordances) {
      const double p = u.available_probability[static_cast<int>(a)];
      if (p < 0) continue;
      affordance::v1::AffordanceValue* value = out->add_affordances();
      value->set_affordance(ToProtoAffordance(a));
      value->set_state(p >= 0.5 ? affordance::v1::AVAILABLE : affordance::v1::ABSENT);
      value->set_source(affordance::v1::ESTIMATED);
      value->set_confidence(p >= 0.5 ? p : 1 - p);
    }
  }
  affordance::v1::StageTimings* t = response->mutable_timings();
  t->set_decode_ms(result.timings.decode_ms);
  t->set_segment_ms(result.timings.segment_ms);
  t->set_recognize_ms(result.timings.recognize_ms);
  t->set_affordances_ms(result.timings.affordances_ms);
  t->set_total_ms(result.timings.total_ms);
  response->set_overlay_png(result.overlay_png);
}

void ToProto(const storage::ModelRecord& record, affordance::v1::ModelSummary* summary) {
  summary->set_id(record.id);
  summary->set_name(record.name);
  summary->set_category(record.category);
  summary->set_vertex_count(record.vertex_count);
  summary->set_face_count(record.face_count);
  summary->set_stable_pose_count(record.stable_pose_count);
  summary->set_mesh_sha256(record.mesh_sha256);
  summary->set_created_at(record.created_at);
  summary->set_has_part_labels(record.part_labelled_vertices > 0);
}

void ToProto(const storage::ModelRecord& record, affordance::v1::Model* model) {
  ToProto(record, model->mutable_summary());
  model->set_mesh_format(record.mesh_format);
  model->set_mesh_bytes(record.mesh_size);
  model->set_scale_to_m(record.scale_to_m);
  model->set_up_axis(record.up_axis);
  affordance::v1::MassProperties* mass = model->mutable_mass();
  mass->set_watertight(record.watertight);
  mass->set_volume_m3(record.volume_m3);
  SetVec3(record.center_of_mass, mass->mutable_center_of_mass());
  mass->set_center_of_mass_method(record.center_of_mass_method);
  mass->set_surface_area_m2(record.surface_area_m2);
  mass->set_hull_volume_m3(record.hull_volume_m3);
  SetVec3(record.bbox_min, model->mutable_bbox_min());
  SetVec3(record.bbox_max, model->mutable_bbox_max());
  for (const storage::StablePoseRecord& p : record.stable_poses) {
    affordance::v1::StablePose* pose = model->add_stable_poses();
    pose->set_index(p.index);
    SetVec3(p.up, pose->mutable_up());
    pose->set_probability(p.probability);
    pose->set_tipping_angle_rad(p.tipping_angle_rad);
    pose->set_stability_margin_m(p.stability_margin_m);
    pose->set_com_height_m(p.com_height_m);
    pose->set_support_area_m2(p.support_area_m2);
    SetTransform(p.table_from_model, pose->mutable_table_from_model());
    for (const Eigen::Vector3d& v : p.support_polygon) SetVec3(v, pose->add_support_polygon());
    if (const std::optional<PoseEvidence> e = UnpackPoseEvidence(p.evidence); e.has_value()) {
      affordance::v1::ComputedEvidence* out = pose->mutable_evidence();
      out->set_liquid_volume_m3(e->liquid_volume_m3);
      out->set_liquid_depth_m(e->liquid_depth_m);
      out->set_liquid_opening_m2(e->liquid_opening_m2);
      out->set_contained_volume_m3(e->contained_volume_m3);
      out->set_contained_depth_m(e->contained_depth_m);
      out->set_rolling_height_change(e->rolling_height_change);
      out->set_flat_top_diameter_m(e->flat_top_diameter_m);
      out->set_flat_top_height_m(e->flat_top_height_m);
      out->set_seat_diameter_m(e->seat_diameter_m);
      out->set_seat_height_m(e->seat_height_m);
      out->set_voxel_m(e->voxel_m);
    }
  }
  const std::vector<PoseAffordances> resolved = ResolveModelAffordances(record);
  for (size_t i = 0; i < resolved.size(); ++i) {
    affordance::v1::StablePose* pose = model->mutable_stable_poses(static_cast<int>(i));
    for (Affordance a : kAllAffordances) {
      SetAffordanceValue(a, resolved[i][static_cast<int>(a)], pose->add_affordances());
    }
  }
  if (!record.part_labels.empty()) {
    absl::StatusOr<std::vector<PartLabel>> parts = UnpackPartLabels(record.part_labels);
    if (parts.ok()) {
      const std::array<int, kPartLabelCount> counts = CountPartLabels(*parts);
      for (int l = 0; l < kPartLabelCount; ++l) {
        affordance::v1::PartLabelCount* count = model->add_part_labels();
        count->set_label(static_cast<affordance::v1::PartAffordance>(l));
        count->set_name(PartLabelName(static_cast<PartLabel>(l)));
        count->set_vertices(counts[l]);
      }
    }
  }
  for (const storage::AffordanceLabelRecord& l : record.labels) {
    const absl::StatusOr<Affordance> a = ParseAffordance(l.affordance);
    if (!a.ok()) continue;
    affordance::v1::StoredLabel* label = model->add_labels();
    label->set_affordance(ToProtoAffordance(*a));
    for (const std::string& rule : l.rules) label->add_rules(rule);
    label->set_tolerance_deg(l.tolerance_deg);
    label->set_up_axis(l.up_axis);
    label->set_per_pose(l.per_pose);
  }
  if (record.prediction.has_value()) {
    model->set_classifier_version(record.prediction->classifier_version);
  }
  for (const std::string& w : record.warnings) model->add_warnings(w);
}

void ToProto(const storage::JobRecord& record, affordance::v1::Job* job) {
  job->set_id(record.id);
  job->set_kind(record.kind);
  job->set_state(JobStateToProto(record.state));
  job->set_progress(record.progress);
  job->set_message(record.message);
  job->set_created_at(record.created_at);
  job->set_started_at(record.started_at);
  job->set_finished_at(record.finished_at);
  job->set_classifier_version(record.classifier_version);
  job->set_params_json(record.params);
}

void ToProto(const storage::ClassifierVersionRecord& record, bool all_metrics,
             affordance::v1::ClassifierVersion* version) {
  version->set_version(record.version);
  version->set_created_at(record.created_at);
  version->set_training_set_sha256(record.training_set_sha256);
  version->set_serving(record.serving);
  version->set_job_id(record.job_id);
  version->set_model_count(record.model_count);
  version->set_example_count(record.example_count);
  version->set_training_seconds(record.training_seconds);
  version->set_params_json(record.params);
  const nlohmann::json metrics = nlohmann::json::parse(record.metrics, nullptr, false);
  if (!metrics.is_array()) return;
  for (const nlohmann::json& m : metrics) {
    if (!all_metrics && !m.value("selected", false)) continue;
    const absl::StatusOr<Affordance> a = ParseAffordance(m.value("affordance", ""));
    if (!a.ok()) continue;
    affordance::v1::ClassifierMetric* out = version->add_metrics();
    out->set_affordance(ToProtoAffordance(*a));
    out->set_pose_descriptor(m.value("descriptor", ""));
    out->set_classifier(m.value("classifier", ""));
    out->set_params(m.value("params", ""));
    out->set_cv_accuracy(m.value("cv_accuracy", 0.0));
    out->set_cv_balanced_accuracy(m.value("cv_balanced_accuracy", 0.0));
    out->set_examples(m.value("examples", 0));
    out->set_positives(m.value("positives", 0));
    out->set_selected(m.value("selected", false));
  }
}

}  // namespace afford
