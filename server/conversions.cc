#include "server/conversions.h"

namespace afford {
namespace {

void SetVec3(const Eigen::Vector3d& v, affordance::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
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
  for (const std::string& w : record.warnings) model->add_warnings(w);
}

}  // namespace afford
