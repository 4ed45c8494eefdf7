#include "server/conversions.h"

#include <nlohmann/json.hpp>

#include "core/affordances.h"
#include "server/affordance_state.h"

namespace afford {
namespace {

void SetVec3(const Eigen::Vector3d& v, affordance::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

affordance::v1::AffordanceState ToProto(AffordanceState state) {
  switch (state) {
    case AffordanceState::kAvailable: return affordance::v1::AVAILABLE;
    case AffordanceState::kHidden: return affordance::v1::HIDDEN;
    case AffordanceState::kAbsent: return affordance::v1::ABSENT;
  }
  return affordance::v1::STATE_UNSPECIFIED;
}

affordance::v1::AffordanceSource ToProto(AffordanceSource source) {
  switch (source) {
    case AffordanceSource::kLabel: return affordance::v1::LABEL;
    case AffordanceSource::kPredicted: return affordance::v1::PREDICTED;
    case AffordanceSource::kComputed: return affordance::v1::COMPUTED;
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

}  // namespace

void ToProto(const storage::ModelRecord& record, affordance::v1::ModelSummary* summary) {
  summary->set_id(record.id);
  summary->set_name(record.name);
  summary->set_category(record.category);
  summary->set_vertex_count(record.vertex_count);
  summary->set_face_count(record.face_count);
  summary->set_stable_pose_count(record.stable_pose_count);
  summary->set_mesh_sha256(record.mesh_sha256);
  summary->set_created_at(record.created_at);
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
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) pose->mutable_table_from_model()->add_m(p.table_from_model(r, c));
    }
    for (const Eigen::Vector3d& v : p.support_polygon) SetVec3(v, pose->add_support_polygon());
  }
  const std::vector<PoseAffordances> resolved = ResolveModelAffordances(record);
  for (size_t i = 0; i < resolved.size(); ++i) {
    affordance::v1::StablePose* pose = model->mutable_stable_poses(static_cast<int>(i));
    for (Affordance a : kAllAffordances) {
      const ResolvedAffordance& r = resolved[i][static_cast<int>(a)];
      affordance::v1::AffordanceValue* v = pose->add_affordances();
      v->set_affordance(ToProtoAffordance(a));
      v->set_state(ToProto(r.state));
      v->set_source(ToProto(r.source));
      v->set_confidence(r.confidence);
      if (r.computed_state) v->set_computed_state(ToProto(*r.computed_state));
      if (r.predicted_state) v->set_predicted_state(ToProto(*r.predicted_state));
      if (r.predicted_confidence) v->set_predicted_confidence(*r.predicted_confidence);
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
