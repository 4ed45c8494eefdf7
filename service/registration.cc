#include "service/registration.h"

#include <cctype>
#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/geometry/mesh_io.h"
#include "core/geometry/primitives.h"
#include "core/stable_poses/model_analysis.h"
#include "service/affordance_learner.h"
#include "service/model_meshes.h"
#include "sim/demo_models.h"

namespace afford {

absl::Status ValidateModelName(const std::string& name) {
  if (name.empty() || name.size() > 128) {
    return absl::InvalidArgumentError(
        absl::StrCat("model name must have 1 to 128 characters; got ", name.size()));
  }
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') {
      return absl::InvalidArgumentError(absl::StrCat("model name '", name, "' has the character '",
                                                     std::string(1, c),
                                                     "'; use letters, digits, '_', '-' and '.'"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<UploadAnalysis> AnalyseUpload(std::string_view mesh_bytes,
                                             const UploadAnalysisOptions& upload) {
  ModelAnalysisOptions options;
  options.import.format = upload.format;
  options.import.scale_to_m = upload.scale_to_m == 0 ? 1.0 : upload.scale_to_m;
  options.import.max_faces = upload.max_faces;
  options.import.max_vertices = upload.max_vertices;
  const auto start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(ModelAnalysis analysis, AnalyzeModel(mesh_bytes, options));
  ASSIGN_OR_RETURN(const std::vector<PartLabel> part_labels,
                   ImportPartLabels(mesh_bytes, options.import.format, options.import.scale_to_m,
                                    analysis.imported.mesh, upload.part_labels));
  const auto analysed = std::chrono::steady_clock::now();

  UploadAnalysis result;
  storage::ModelRecord& record = result.record;
  record.mesh_format = options.import.format;
  for (char& c : record.mesh_format) c = static_cast<char>(std::tolower(c));
  record.scale_to_m = options.import.scale_to_m;
  record.vertex_count = static_cast<int>(analysis.imported.mesh.vertices.size());
  record.face_count = static_cast<int>(analysis.imported.mesh.faces.size());
  record.watertight = analysis.mass.watertight;
  record.volume_m3 = analysis.mass.center_of_mass_method == "solid" ? analysis.mass.volume_m3 : 0;
  record.hull_volume_m3 = analysis.hull_volume_m3;
  record.surface_area_m2 = analysis.mass.surface_area_m2;
  record.center_of_mass = analysis.mass.center_of_mass;
  record.center_of_mass_method = analysis.mass.center_of_mass_method;
  record.bbox_min = analysis.bounding_box.min;
  record.bbox_max = analysis.bounding_box.max;
  record.warnings = analysis.warnings;
  record.part_labels = PackPartLabels(part_labels);
  for (size_t i = 0; i < analysis.stable.poses.size(); ++i) {
    const StablePose& pose = analysis.stable.poses[i];
    storage::StablePoseRecord p;
    p.index = static_cast<int>(i);
    p.up = pose.up;
    p.probability = pose.probability;
    p.tipping_angle_rad = pose.tipping_angle_rad;
    p.stability_margin_m = pose.stability_margin_m;
    p.com_height_m = pose.com_height_m;
    p.support_area_m2 = pose.support_area_m2;
    p.table_from_model = pose.table_from_model.matrix();
    p.support_polygon = pose.support_polygon;
    record.stable_poses.push_back(std::move(p));
  }
  ASSIGN_OR_RETURN(const std::vector<PoseEvidence> evidence,
                   ComputeModelEvidence(analysis.imported.mesh, analysis.mass.center_of_mass,
                                        ModelPosesOf(analysis.stable.poses), upload.evidence));
  for (size_t i = 0; i < evidence.size(); ++i) {
    record.stable_poses[i].evidence = PackPoseEvidence(evidence[i]);
  }
  const auto measured = std::chrono::steady_clock::now();
  result.mesh = std::move(analysis.imported.mesh);
  result.analysis_ms = std::chrono::duration<double, std::milli>(analysed - start).count();
  result.evidence_ms = std::chrono::duration<double, std::milli>(measured - analysed).count();
  return result;
}

absl::StatusOr<RegistrationResult> RegisterModel(storage::ModelStore& store,
                                                 RegistrationRequest request,
                                                 const RegistrationLimits& limits,
                                                 const AffordanceLearner* learner) {
  RETURN_IF_ERROR(ValidateModelName(request.name));
  const std::string up_axis = request.up_axis.empty() ? "+Z" : request.up_axis;
  RETURN_IF_ERROR(ParseUpAxis(up_axis).status());

  UploadAnalysisOptions upload;
  upload.format = request.format;
  upload.scale_to_m = request.scale_to_m;
  upload.max_faces = limits.max_faces;
  upload.max_vertices = limits.max_vertices;
  upload.part_labels = request.part_labels;
  upload.evidence = limits.evidence;
  ASSIGN_OR_RETURN(UploadAnalysis analysis, limits.analyser
                                                ? limits.analyser(request.mesh_bytes, upload)
                                                : AnalyseUpload(request.mesh_bytes, upload));
  const auto measured = std::chrono::steady_clock::now();

  storage::ModelRecord& record = analysis.record;
  record.name = request.name;
  record.category = request.category;
  record.mesh_size = static_cast<int64_t>(request.mesh_bytes.size());
  record.mesh_sha256 = Sha256Hex(request.mesh_bytes);
  record.mesh_bytes = std::move(request.mesh_bytes);  // tens of MB for a scan: not copied
  record.up_axis = up_axis;
  if (learner != nullptr) {
    RETURN_IF_ERROR(learner->PredictForNewModel(analysis.mesh, record));
  }
  const auto predicted = std::chrono::steady_clock::now();

  RegistrationResult result;
  if (request.replace) {
    absl::StatusOr<int64_t> id = store.ReplaceModel(record);
    if (id.ok()) {
      result.replaced = true;
    } else if (id.status().code() == absl::StatusCode::kNotFound) {
      id = store.AddModel(record);
    }
    if (!id.ok()) return id.status();
  } else {
    RETURN_IF_ERROR(store.AddModel(record).status());
  }
  const auto stored = std::chrono::steady_clock::now();
  result.analysis_ms = analysis.analysis_ms;
  result.evidence_ms = analysis.evidence_ms;
  result.isolation_ms = analysis.isolation_ms;
  result.predict_ms = std::chrono::duration<double, std::milli>(predicted - measured).count();
  result.store_ms = std::chrono::duration<double, std::milli>(stored - predicted).count();
  ASSIGN_OR_RETURN(result.model, store.GetModel(request.name, /*with_mesh=*/false));
  return result;
}

absl::StatusOr<int> SeedDemoModels(storage::ModelStore& store, const EvidenceOptions& evidence) {
  constexpr char kSeeded[] = "demo_models_seeded";
  absl::StatusOr<std::string> seeded = store.GetSetting(kSeeded);
  if (seeded.ok()) return 0;
  if (seeded.status().code() != absl::StatusCode::kNotFound) return seeded.status();
  int added = 0;
  for (const DemoModel& demo : MakeDemoModels()) {
    RegistrationRequest request;
    request.name = demo.name;
    request.category = demo.category;
    request.format = "ply";
    if (demo.part_labels.empty()) {
      request.mesh_bytes = WritePlyBinary(demo.mesh);
    } else {
      request.mesh_bytes = WriteLabelledPlyBinary(demo.mesh, demo.part_labels);
      request.part_labels.kind = PartLabelSource::Kind::kPlyProperty;
    }
    RegistrationLimits limits;
    limits.evidence = evidence;
    absl::StatusOr<RegistrationResult> result = RegisterModel(store, std::move(request), limits);
    if (result.ok()) {
      ++added;
    } else if (result.status().code() != absl::StatusCode::kAlreadyExists) {
      return result.status();
    }
  }
  RETURN_IF_ERROR(store.PutSetting(kSeeded, "1"));
  return added;
}

absl::StatusOr<int> FillMissingEvidence(storage::ModelStore& store, const EvidenceOptions& options,
                                        const std::atomic<bool>& stop) {
  // Evidence made under other settings (or an older algorithm) is made again.
  constexpr char kEvidenceParams[] = "evidence_params";
  const std::string params = EvidenceParamsKey(options);
  const absl::StatusOr<std::string> stored_params = store.GetSetting(kEvidenceParams);
  if (!stored_params.ok() && stored_params.status().code() != absl::StatusCode::kNotFound) {
    return stored_params.status();
  }
  const bool all = stored_params.ok() && *stored_params != params;
  ASSIGN_OR_RETURN(const std::vector<storage::ModelRecord> models, store.ListModels(""));
  int filled = 0;
  for (const storage::ModelRecord& summary : models) {
    if (stop.load()) return filled;  // the setting stays: the next start goes on
    absl::StatusOr<storage::ModelRecord> model = store.GetModel(summary.name, /*with_mesh=*/true);
    if (!model.ok()) continue;  // deleted meanwhile
    bool missing = all;
    for (const auto& p : model->stable_poses)
      missing |= !UnpackPoseEvidence(p.evidence).has_value();
    if (!missing) continue;
    const absl::StatusOr<TriangleMesh> mesh = ImportStoredMesh(*model);
    if (!mesh.ok()) continue;
    std::vector<StablePose> stable;
    for (const auto& p : model->stable_poses) stable.push_back(ToStablePose(p));
    absl::StatusOr<std::vector<PoseEvidence>> evidence =
        ComputeModelEvidence(*mesh, model->center_of_mass, ModelPosesOf(stable), options);
    if (!evidence.ok()) continue;
    std::vector<std::vector<double>> packed;
    for (const PoseEvidence& e : *evidence) packed.push_back(PackPoseEvidence(e));
    const absl::Status stored = store.PutPoseEvidence(model->id, model->mesh_sha256, packed);
    if (stored.ok()) {
      ++filled;
    } else if (stored.code() != absl::StatusCode::kNotFound &&
               stored.code() != absl::StatusCode::kFailedPrecondition) {
      return stored;
    }
  }
  RETURN_IF_ERROR(store.PutSetting(kEvidenceParams, params));
  return filled;
}

StablePose ToStablePose(const storage::StablePoseRecord& record) {
  StablePose pose;
  pose.up = record.up;
  pose.table_from_model.matrix() = record.table_from_model;
  pose.probability = record.probability;
  pose.stability_margin_m = record.stability_margin_m;
  pose.com_height_m = record.com_height_m;
  pose.tipping_angle_rad = record.tipping_angle_rad;
  pose.support_area_m2 = record.support_area_m2;
  pose.support_polygon = record.support_polygon;
  return pose;
}

}  // namespace afford
