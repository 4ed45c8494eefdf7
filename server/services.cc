#include "server/services.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <optional>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/geometry/mesh_io.h"
#include "core/logging/log.h"
#include "core/render/pose_render.h"
#include "server/conversions.h"
#include "server/grpc_status.h"
#include "service/annotation.h"
#include "service/label_images.h"
#include "service/registration.h"

namespace afford {
namespace {

namespace pb = ::affordance::v1;

grpc::Status NotLoadedYet() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                      "this replica has not loaded a snapshot of the writer's database yet; "
                      "retry in a few seconds");
}

grpc::Status WriterOnly(const char* method, const std::string& writer) {
  return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                      absl::StrCat(method, " changes the models: this server is a read replica of ",
                                   writer, "; send it there"));
}

}  // namespace

// Every RPC starts by checking the caller's role (server/access.h); __func__ names the RPC.
#define AFFORD_AUTHORIZE(role)                                                          \
  if (grpc::Status denied = access_->Authorize(*context, role, __func__); !denied.ok()) \
  return denied

// The models this call works on, to its end: a replica may swap in a newer copy meanwhile.
#define AFFORD_SERVING(models)                                             \
  const std::shared_ptr<const ServingModels> models = serving_->Current(); \
  if (!models) return NotLoadedYet()

// Calls that write go to the writer; a replica names it.
#define AFFORD_WRITER_ONLY() \
  if (!writer_.empty()) return WriterOnly(__func__, writer_)

grpc::Status ModelAdminService::AddModel(grpc::ServerContext* context,
                                         grpc::ServerReader<pb::AddModelRequest>* reader,
                                         pb::AddModelResponse* response) {
  AFFORD_AUTHORIZE(Role::kAdmin);
  AFFORD_WRITER_ONLY();
  AFFORD_SERVING(models);
  const auto start = std::chrono::steady_clock::now();
  pb::AddModelRequest message;
  if (!reader->Read(&message) || !message.has_header()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "AddModel expects a first message with the header (name, format, ...), "
                        "then the mesh file in chunks");
  }
  const pb::MeshHeader header = message.header();
  if (header.total_bytes() > limits_.max_mesh_bytes) {
    return grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat("mesh of ", header.total_bytes(), " bytes exceeds the limit of ",
                     limits_.max_mesh_bytes, " bytes"));
  }
  RegistrationRequest request;
  request.name = header.name();
  request.category = header.category();
  request.format = header.format();
  request.scale_to_m = header.scale_to_m();
  request.up_axis = header.up_axis();
  request.replace = header.replace();
  absl::StatusOr<PartLabelSource> part_labels = FromProto(header.part_labels());
  if (!part_labels.ok()) return ToGrpcStatus(part_labels.status());
  request.part_labels = *std::move(part_labels);
  // What the client claims is only a hint: a header announcing the limit and then silence
  // must not hold the limit's memory. Beyond this the buffer grows as chunks arrive.
  constexpr int64_t kReserveAtMostBytes = 8 << 20;
  if (header.total_bytes() > 0)
    request.mesh_bytes.reserve(std::min(header.total_bytes(), kReserveAtMostBytes));
  while (reader->Read(&message)) {
    if (context->IsCancelled())
      return grpc::Status(grpc::StatusCode::CANCELLED, "client cancelled");
    if (message.has_header()) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                          "AddModel got a second header; send one header, then only chunks");
    }
    if (static_cast<int64_t>(request.mesh_bytes.size() + message.chunk().size()) >
        limits_.max_mesh_bytes) {
      return grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          absl::StrCat("mesh upload exceeds the limit of ", limits_.max_mesh_bytes, " bytes"));
    }
    request.mesh_bytes += message.chunk();
  }
  if (header.total_bytes() > 0 &&
      static_cast<int64_t>(request.mesh_bytes.size()) != header.total_bytes()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        absl::StrCat("header announced ", header.total_bytes(), " bytes but ",
                                     request.mesh_bytes.size(), " arrived"));
  }
  RegistrationLimits limits;
  limits.max_faces = limits_.max_faces;
  limits.max_vertices = limits_.max_vertices;
  limits.analyser = limits_.analyser;
  limits.evidence = limits_.evidence;
  const double receive_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const size_t mesh_size = request.mesh_bytes.size();
  // Each analysis may take its memory limit: only a few run at once.
  struct InFlight {
    std::atomic<int>& count;
    ~InFlight() { --count; }
  } in_flight{analyses_in_flight_};
  if (++analyses_in_flight_ > limits_.max_concurrent_analyses) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        absl::StrCat(limits_.max_concurrent_analyses,
                                     " meshes are being analysed already; retry in a few seconds"));
  }
  absl::StatusOr<RegistrationResult> result =
      RegisterModel(*models->store, std::move(request), limits, models->learner.get());
  if (!result.ok()) {
    Log(LogLevel::kWarning).With("model", header.name())
        << "AddModel '" << header.name() << "' refused: " << result.status();
    return ToGrpcStatus(result.status());
  }
  Log().With("model", header.name())
      << "registered '" << header.name() << "' (" << mesh_size << " bytes, "
      << result->model.face_count << " faces, " << result->model.stable_pose_count
      << " stable poses): receive " << receive_ms << " ms, analysis " << result->analysis_ms
      << " ms, evidence " << result->evidence_ms << " ms, isolation " << result->isolation_ms
      << " ms, store " << result->store_ms << " ms";
  models->catalog->ModelChanged(header.name());
  ToProto(result->model, response->mutable_model());
  response->mutable_model()->set_recognition_views(models->catalog->StateOf(header.name()));
  response->set_replaced(result->replaced);
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::ListModels(grpc::ServerContext* context,
                                           const pb::ListModelsRequest* request,
                                           pb::ListModelsResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<std::vector<storage::ModelRecord>> listed =
      models->store->ListModels(request->category());
  if (!listed.ok()) return ToGrpcStatus(listed.status());
  for (const storage::ModelRecord& m : *listed) {
    pb::ModelSummary* summary = response->add_models();
    ToProto(m, summary);
    summary->set_recognition_views(models->catalog->StateOf(m.name));
  }
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::GetModel(grpc::ServerContext* context,
                                         const pb::GetModelRequest* request, pb::Model* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<storage::ModelRecord> model = models->store->GetModel(request->name(), false);
  if (!model.ok()) return ToGrpcStatus(model.status());
  if (request->has_classifier_version()) {
    absl::StatusOr<storage::PredictionRecord> prediction =
        models->store->GetPrediction(model->id, request->classifier_version());
    if (!prediction.ok()) {
      return grpc::Status(
          ToGrpcStatus(prediction.status()).error_code(),
          absl::StrCat("classifier version ", request->classifier_version(),
                       " has no predictions for model '", request->name(),
                       "' (not a version, or trained before the model was added; rolling back "
                       "to it predicts the model)"));
    }
    model->prediction = *std::move(prediction);
  }
  ToProto(*model, response);
  response->set_recognition_views(models->catalog->StateOf(model->name));
  response->set_coloured_vertices(models->catalog->ColouredVertices(model->name));
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::DeleteModel(grpc::ServerContext* context,
                                            const pb::DeleteModelRequest* request,
                                            pb::DeleteModelResponse*) {
  AFFORD_AUTHORIZE(Role::kAdmin);
  AFFORD_WRITER_ONLY();
  AFFORD_SERVING(models);
  const absl::Status deleted = models->store->DeleteModel(request->name());
  if (deleted.ok()) models->catalog->ModelChanged(request->name());
  return ToGrpcStatus(deleted);
}

grpc::Status ModelAdminService::GetModelMesh(grpc::ServerContext* context,
                                             const pb::GetModelMeshRequest* request,
                                             pb::ModelMesh* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<std::shared_ptr<const StoredMesh>> mesh = models->meshes->Get(request->name());
  if (!mesh.ok()) return ToGrpcStatus(mesh.status());
  const TriangleMesh& triangles = (*mesh)->mesh;
  response->set_name(request->name());
  response->mutable_positions()->Reserve(static_cast<int>(3 * triangles.vertices.size()));
  for (const Eigen::Vector3d& v : triangles.vertices) {
    for (int k = 0; k < 3; ++k) response->add_positions(static_cast<float>(v[k]));
  }
  response->mutable_triangles()->Reserve(static_cast<int>(3 * triangles.faces.size()));
  for (const Eigen::Vector3i& f : triangles.faces) {
    for (int k = 0; k < 3; ++k) response->add_triangles(static_cast<uint32_t>(f[k]));
  }
  for (const PartLabel label : (*mesh)->part_labels) {
    response->add_part_labels(static_cast<pb::PartAffordance>(label));
  }
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::RenderModel(grpc::ServerContext* context,
                                            const pb::RenderModelRequest* request,
                                            pb::RenderModelResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<storage::ModelRecord> model = models->store->GetModel(request->name(), false);
  if (!model.ok()) return ToGrpcStatus(model.status());
  const int pose_count = static_cast<int>(model->stable_poses.size());
  if (request->pose_index() < 0 || request->pose_index() >= pose_count) {
    return grpc::Status(
        grpc::StatusCode::INVALID_ARGUMENT,
        absl::StrCat("model '", request->name(), "' has ", pose_count, " stable poses (0..",
                     pose_count - 1, "); pose ", request->pose_index(), " does not exist"));
  }
  absl::StatusOr<std::shared_ptr<const StoredMesh>> mesh = models->meshes->Get(request->name());
  if (!mesh.ok()) return ToGrpcStatus(mesh.status());
  if (request->part_labels() && (*mesh)->part_labels.empty()) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        absl::StrCat("model '", request->name(),
                                     "' has no part labels; register it with labels (a PLY "
                                     "property, vertex colours or a label file)"));
  }
  const storage::StablePoseRecord& record = model->stable_poses[request->pose_index()];
  PoseRenderOptions options;
  options.width_px = request->width_px() == 0 ? 640 : request->width_px();
  options.height_px = request->height_px() == 0 ? 480 : request->height_px();
  options.caption =
      absl::StrCat(request->name(), "  pose ", record.index, "/", pose_count,
                   "  p=", absl::SixDigits(record.probability),
                   "  tip=", absl::SixDigits(record.tipping_angle_rad * 180 / M_PI), " deg");
  if (request->part_labels()) options.part_labels = &(*mesh)->part_labels;
  absl::StatusOr<std::string> png =
      RenderStablePosePng((*mesh)->mesh, ToStablePose(record), options);
  if (!png.ok()) return ToGrpcStatus(png.status());
  response->set_png(std::move(*png));
  return grpc::Status::OK;
}

namespace {

absl::StatusOr<Affordance> FromProto(pb::Affordance affordance) {
  const int index = static_cast<int>(affordance) - 1;
  if (index < 0 || index >= kAffordanceCount) {
    return absl::InvalidArgumentError(absl::StrCat(
        "affordance ", static_cast<int>(affordance),
        " is not one of ROLLABLE, CONTAINMENT, LIQUID_CONTAINMENT, UNSTABLE, STACKABLE_ONTO, "
        "SITTABLE"));
  }
  return static_cast<Affordance>(index);
}

absl::StatusOr<std::vector<LabelChange>> LabelChangesFromProto(const pb::LabelModelRequest& r) {
  std::vector<LabelChange> changes;
  for (const pb::AffordanceLabel& label : r.labels()) {
    LabelChange change;
    ASSIGN_OR_RETURN(change.affordance, FromProto(label.affordance()));
    switch (label.how_case()) {
      case pb::AffordanceLabel::kRules:
        change.kind = LabelChange::Kind::kRules;
        change.rules.assign(label.rules().rules().begin(), label.rules().rules().end());
        change.tolerance_deg = label.rules().tolerance_deg();
        change.up_axis = label.rules().up_axis();
        break;
      case pb::AffordanceLabel::kPerPose:
        change.kind = LabelChange::Kind::kPerPose;
        for (const pb::PoseLabel& p : label.per_pose().poses()) {
          change.per_pose.emplace_back(p.pose_index(), p.clear()       ? PoseLabel::kUnlabelled
                                                       : p.uncertain() ? PoseLabel::kUncertain
                                                       : p.available() ? PoseLabel::kAvailable
                                                                       : PoseLabel::kNotAvailable);
        }
        break;
      case pb::AffordanceLabel::kClear:
        change.kind = LabelChange::Kind::kClear;
        break;
      case pb::AffordanceLabel::HOW_NOT_SET:
        return absl::InvalidArgumentError(absl::StrCat("label for ",
                                                       AffordanceName(change.affordance),
                                                       " says neither rules, per_pose nor clear"));
    }
    changes.push_back(std::move(change));
  }
  return changes;
}

absl::StatusOr<RetrainOptions> RetrainOptionsFromProto(const pb::RetrainRequest& r) {
  RetrainOptions o;
  o.training.folds = r.folds() == 0 ? 2 : r.folds();
  o.training.seed = r.seed() == 0 ? 1 : static_cast<uint64_t>(r.seed());
  // By default the candidates whose figures on held-out sources and categories are reported
  // (docs/evaluation.md): 57 models train in about 3 s; the paper's full set on request.
  o.training.descriptors = {PoseDescriptor::kGeometry, PoseDescriptor::kNds3,
                            PoseDescriptor::kEvidence};
  o.training.classifiers = {ClassifierKind::kSvm, ClassifierKind::kRandomForest};
  if (r.descriptors_size() > 0) {
    o.training.descriptors.clear();
    for (const std::string& d : r.descriptors()) {
      ASSIGN_OR_RETURN(const PoseDescriptor descriptor, ParsePoseDescriptor(d));
      o.training.descriptors.push_back(descriptor);
    }
  }
  if (r.classifiers_size() > 0) {
    o.training.classifiers.clear();
    for (const std::string& c : r.classifiers()) {
      ASSIGN_OR_RETURN(const ClassifierKind kind, ParseClassifierKind(c));
      o.training.classifiers.push_back(kind);
    }
  }
  o.training.combined_descriptor = !r.no_combined_descriptor();
  if (r.pose_coverage() < 0 || r.pose_coverage() > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("pose_coverage must be in [0, 1]; got ", r.pose_coverage()));
  }
  if (r.pose_coverage() > 0) o.poses.coverage = r.pose_coverage();
  if (r.max_poses_per_model() < 0) {
    return absl::InvalidArgumentError("max_poses_per_model must not be negative");
  }
  if (r.max_poses_per_model() > 0) o.poses.max_poses = r.max_poses_per_model();
  if (r.procedural_per_family() < 0 || r.procedural_per_family() > kMaxProceduralPerFamily) {
    return absl::InvalidArgumentError(absl::StrCat("procedural_per_family must be 0 to ",
                                                   kMaxProceduralPerFamily, "; got ",
                                                   r.procedural_per_family()));
  }
  o.procedural_per_family = r.procedural_per_family();
  return o;
}

}  // namespace

grpc::Status ModelAdminService::LabelModel(grpc::ServerContext* context,
                                           const pb::LabelModelRequest* request,
                                           pb::LabelModelResponse* response) {
  AFFORD_AUTHORIZE(Role::kAdmin);
  AFFORD_WRITER_ONLY();
  AFFORD_SERVING(models);
  absl::StatusOr<std::vector<LabelChange>> changes = LabelChangesFromProto(*request);
  if (!changes.ok()) return ToGrpcStatus(changes.status());
  absl::StatusOr<storage::ModelRecord> model = models->learner->Label(request->name(), *changes);
  if (!model.ok()) return ToGrpcStatus(model.status());
  ToProto(*model, response->mutable_model());
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::Retrain(grpc::ServerContext* context,
                                        const pb::RetrainRequest* request, pb::Job* response) {
  AFFORD_AUTHORIZE(Role::kAdmin);
  AFFORD_WRITER_ONLY();
  AFFORD_SERVING(models);
  absl::StatusOr<RetrainOptions> options = RetrainOptionsFromProto(*request);
  if (!options.ok()) return ToGrpcStatus(options.status());
  absl::StatusOr<storage::JobRecord> job = models->learner->StartRetrain(*options);
  if (!job.ok()) return ToGrpcStatus(job.status());
  ToProto(*job, response);
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::GetJob(grpc::ServerContext* context,
                                       const pb::GetJobRequest* request, pb::Job* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<storage::JobRecord> job = models->store->GetJob(request->id());
  if (!job.ok()) return ToGrpcStatus(job.status());
  ToProto(*job, response);
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::ListJobs(grpc::ServerContext* context, const pb::ListJobsRequest*,
                                         pb::ListJobsResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<std::vector<storage::JobRecord>> jobs = models->store->ListJobs();
  if (!jobs.ok()) return ToGrpcStatus(jobs.status());
  for (const storage::JobRecord& j : *jobs) ToProto(j, response->add_jobs());
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::CancelJob(grpc::ServerContext* context,
                                          const pb::CancelJobRequest* request, pb::Job* response) {
  AFFORD_AUTHORIZE(Role::kAdmin);
  AFFORD_WRITER_ONLY();
  AFFORD_SERVING(models);
  absl::StatusOr<storage::JobRecord> job = models->learner->Cancel(request->id());
  if (!job.ok()) return ToGrpcStatus(job.status());
  ToProto(*job, response);
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::ListClassifierVersions(
    grpc::ServerContext* context, const pb::ListClassifierVersionsRequest*,
    pb::ListClassifierVersionsResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<std::vector<storage::ClassifierVersionRecord>> versions =
      models->store->ListClassifierVersions();
  if (!versions.ok()) return ToGrpcStatus(versions.status());
  for (const auto& v : *versions) ToProto(v, /*all_metrics=*/false, response->add_versions());
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::GetClassifierVersion(grpc::ServerContext* context,
                                                     const pb::GetClassifierVersionRequest* request,
                                                     pb::ClassifierVersion* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  absl::StatusOr<storage::ClassifierVersionRecord> version =
      models->store->GetClassifierVersion(request->version());
  if (!version.ok()) return ToGrpcStatus(version.status());
  ToProto(*version, /*all_metrics=*/true, response);
  return grpc::Status::OK;
}

grpc::Status ModelAdminService::RollbackClassifiers(grpc::ServerContext* context,
                                                    const pb::RollbackClassifiersRequest* request,
                                                    pb::ClassifierVersion* response) {
  AFFORD_AUTHORIZE(Role::kAdmin);
  AFFORD_WRITER_ONLY();
  AFFORD_SERVING(models);
  absl::StatusOr<storage::ClassifierVersionRecord> version =
      models->learner->Rollback(request->version());
  if (!version.ok()) return ToGrpcStatus(version.status());
  ToProto(*version, /*all_metrics=*/false, response);
  return grpc::Status::OK;
}

namespace {

// The client's deadline, on the steady clock the pipeline polls.
std::chrono::steady_clock::time_point SteadyDeadline(const grpc::ServerContext& context) {
  if (context.deadline() == std::chrono::system_clock::time_point::max()) {
    return std::chrono::steady_clock::time_point::max();
  }
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
             context.deadline() - std::chrono::system_clock::now());
}

}  // namespace

absl::StatusOr<FrameAdmission::Ticket> PerceptionService::AdmitFrame(
    grpc::ServerContext* context) const {
  int retry_after_ms = 0;
  absl::StatusOr<FrameAdmission::Ticket> ticket = admission_->Admit(
      SteadyDeadline(*context), [context] { return context->IsCancelled(); }, &retry_after_ms);
  // gRPC clients with a retry policy wait this long before they try again.
  if (!ticket.ok() && retry_after_ms > 0) {
    context->AddTrailingMetadata("grpc-retry-pushback-ms", std::to_string(retry_after_ms));
  }
  return ticket;
}

grpc::Status PerceptionService::RecognizeOne(grpc::ServerContext* context,
                                             const pb::RecognizeRequest& request,
                                             pb::RecognizeResponse* response) {
  const auto deadline = SteadyDeadline(*context);
  const auto cancelled = [context] { return context->IsCancelled(); };
  // A slot before the frame is decoded: waiting frames hold only their request bytes.
  absl::StatusOr<FrameAdmission::Ticket> ticket = AdmitFrame(context);
  if (!ticket.ok()) return ToGrpcStatus(ticket.status());
  AFFORD_SERVING(models);
  absl::StatusOr<FrameRequest> frame = FromProto(request);
  if (!frame.ok()) return ToGrpcStatus(frame.status());
  frame->deadline = deadline;
  frame->cancelled = cancelled;
  absl::StatusOr<FrameResult> result =
      RecognizeFrame(*models->store, *models->catalog, *models->records, *frame);
  if (!result.ok()) return ToGrpcStatus(result.status());
  if (on_frame_) on_frame_(result->timings);
  ToProto(*result, response);
  response->set_frame_id(request.frame_id());
  if (request.options().return_part_labels()) {
    // The frame's pinhole (label images ignore lens distortion), the poses found.
    LabelImageRequest labels;
    labels.camera = frame->frame.camera;
    for (const RecognizedModelObject& o : result->objects) {
      labels.models.push_back({o.model, o.hypothesis.camera_from_object});
    }
    absl::StatusOr<LabelImagePngs> images = RenderModelLabels(*models->meshes, labels);
    if (!images.ok()) return ToGrpcStatus(images.status());
    response->set_part_labels_png(std::move(images->palette_png));
  }
  return grpc::Status::OK;
}

grpc::Status PerceptionService::Recognize(grpc::ServerContext* context,
                                          const pb::RecognizeRequest* request,
                                          pb::RecognizeResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  return RecognizeOne(context, *request, response);
}

// One frame at a time: the next is read only when the previous answer is written, so a robot
// that sends faster than the server recognises is held back by gRPC's flow control, and
// nothing queues up here.
grpc::Status PerceptionService::RecognizeStream(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<pb::RecognizeResponse, pb::RecognizeRequest>* stream) {
  AFFORD_AUTHORIZE(Role::kRobot);
  pb::RecognizeRequest request;
  while (stream->Read(&request)) {
    pb::RecognizeResponse response;
    const grpc::Status status = RecognizeOne(context, request, &response);
    if (!status.ok()) {
      // A bad frame ends the stream with its status: the client learns which one (frame_id).
      return grpc::Status(status.error_code(),
                          absl::StrCat("frame ", request.frame_id(), ": ", status.error_message()));
    }
    if (!stream->Write(response)) break;  // the client went away
  }
  return grpc::Status::OK;
}
grpc::Status PerceptionService::RenderLabels(grpc::ServerContext* context,
                                             const pb::RenderLabelsRequest* request,
                                             pb::RenderLabelsResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  // Label images are frames' work too: they wait for a slot among the frames in work.
  absl::StatusOr<FrameAdmission::Ticket> ticket = AdmitFrame(context);
  if (!ticket.ok()) return ToGrpcStatus(ticket.status());
  AFFORD_SERVING(models);
  absl::StatusOr<LabelImageRequest> render = FromProto(*request);
  if (!render.ok()) return ToGrpcStatus(render.status());
  absl::StatusOr<LabelImagePngs> images = RenderModelLabels(*models->meshes, *render);
  if (!images.ok()) return ToGrpcStatus(images.status());
  response->set_palette_png(std::move(images->palette_png));
  response->set_index_png(std::move(images->index_png));
  return grpc::Status::OK;
}
grpc::Status PerceptionService::RefinePose(grpc::ServerContext* context,
                                           const pb::RefinePoseRequest* request,
                                           pb::RefinePoseResponse* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  absl::StatusOr<FrameAdmission::Ticket> ticket = AdmitFrame(context);
  if (!ticket.ok()) return ToGrpcStatus(ticket.status());
  AFFORD_SERVING(models);
  if (!request->has_frame() || !request->has_initial()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "RefinePose needs a depth frame and the initial pose of a model");
  }
  absl::StatusOr<EncodedDepthFrame> frame = FromProto(request->frame());
  if (!frame.ok()) return ToGrpcStatus(frame.status());
  absl::StatusOr<DepthImage> depth = DecodeDepthFrame(*frame);
  if (!depth.ok()) return ToGrpcStatus(depth.status());
  absl::StatusOr<Eigen::Isometry3d> initial =
      RigidFromProto(request->initial().camera_from_object(), "initial.camera_from_object");
  if (!initial.ok()) return ToGrpcStatus(initial.status());
  absl::StatusOr<std::shared_ptr<const StoredMesh>> mesh =
      models->meshes->Get(request->initial().model());
  if (!mesh.ok()) return ToGrpcStatus(mesh.status());
  absl::StatusOr<PoseRefinement> refined =
      RefineModelPose((*mesh)->mesh, *depth, frame->camera, *initial);
  if (!refined.ok()) return ToGrpcStatus(refined.status());
  ToProto(*refined, response);
  return grpc::Status::OK;
}

// Like RecognizeStream, one frame in flight: the next is read when this one's answer is out.
grpc::Status PerceptionService::AnnotateSequence(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<pb::AnnotateFrameResponse, pb::AnnotateFrameRequest>* stream) {
  AFFORD_AUTHORIZE(Role::kRobot);
  AFFORD_SERVING(models);
  pb::AnnotateFrameRequest request;
  if (!stream->Read(&request)) return grpc::Status::OK;
  if (!request.has_setup()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "the first AnnotateFrameRequest must carry the setup (objects, markers)");
  }
  absl::StatusOr<AnnotationConfig> config = FromProto(request.setup());
  if (!config.ok()) return ToGrpcStatus(config.status());
  auto frame_error = [&](const absl::Status& status) {
    const grpc::Status g = ToGrpcStatus(status);
    return grpc::Status(g.error_code(),
                        absl::StrCat("frame ", request.frame_id(), ": ", g.error_message()));
  };
  // Each frame waits for a slot among the frames in work, as a recognised frame does.
  std::optional<FrameAdmission::Ticket> ticket;
  auto admit = [&]() -> absl::Status {
    absl::StatusOr<FrameAdmission::Ticket> admitted = AdmitFrame(context);
    if (!admitted.ok()) return admitted.status();
    ticket.emplace(*std::move(admitted));
    return absl::OkStatus();
  };
  if (absl::Status admitted = admit(); !admitted.ok()) return frame_error(admitted);
  absl::StatusOr<EncodedDepthFrame> frame = FromProto(request.frame());
  if (!frame.ok()) return frame_error(frame.status());
  AnnotatedFrame first;
  absl::StatusOr<SequenceAnnotator> annotator = SequenceAnnotator::Start(
      *models->meshes, *std::move(config), *frame, request.frame().rgb_png(), &first);
  if (!annotator.ok()) return frame_error(annotator.status());
  ticket.reset();  // not held while the answer is written and the next frame read
  pb::AnnotateFrameResponse response;
  ToProto(first, &response);
  response.set_frame_id(request.frame_id());
  if (!stream->Write(response)) return grpc::Status::OK;
  while (stream->Read(&request)) {
    if (context->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
    if (request.has_setup()) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                          "only the first AnnotateFrameRequest carries a setup");
    }
    if (absl::Status admitted = admit(); !admitted.ok()) return frame_error(admitted);
    frame = FromProto(request.frame());
    if (!frame.ok()) return frame_error(frame.status());
    absl::StatusOr<AnnotatedFrame> annotated = annotator->Next(*frame, request.frame().rgb_png());
    if (!annotated.ok()) return frame_error(annotated.status());
    ticket.reset();
    response.Clear();
    ToProto(*annotated, &response);
    response.set_frame_id(request.frame_id());
    if (!stream->Write(response)) break;
  }
  return grpc::Status::OK;
}

grpc::Status ReplicationService::GetSnapshot(grpc::ServerContext* context,
                                             const pb::GetSnapshotRequest* request,
                                             grpc::ServerWriter<pb::SnapshotChunk>* writer) {
  AFFORD_AUTHORIZE(Role::kRobot);
  if (publisher_ == nullptr) {
    return grpc::Status(
        grpc::StatusCode::FAILED_PRECONDITION,
        status_.role == "replica"
            ? absl::StrCat("GetSnapshot: this server is a read replica of ", status_.writer,
                           "; replicas copy from the writer only")
            : "GetSnapshot: an in-memory database (--db :memory:) cannot be copied");
  }
  const int wait_s = std::clamp(request->wait_s(), 0, 60);
  absl::StatusOr<SnapshotInfo> snapshot = publisher_->WaitNewer(
      request->after_version(), std::chrono::steady_clock::now() + std::chrono::seconds(wait_s),
      [context] { return context->IsCancelled(); });
  if (!snapshot.ok()) return ToGrpcStatus(snapshot.status());
  if (snapshot->version <= request->after_version()) return grpc::Status::OK;  // nothing newer
  std::ifstream in(snapshot->path, std::ios::binary);
  if (!in) {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        "the snapshot was replaced while it was being sent; ask again");
  }
  Sha256Stream sha;
  std::string buffer(1 << 20, '\0');
  int64_t sent = 0;
  bool first = true;
  while (true) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize n = in.gcount();
    if (n <= 0) break;
    sha.Update(buffer.data(), static_cast<size_t>(n));
    pb::SnapshotChunk chunk;
    if (first) {
      chunk.set_version(snapshot->version);
      chunk.set_total_bytes(snapshot->bytes);
      first = false;
    }
    chunk.set_data(buffer.data(), static_cast<size_t>(n));
    sent += n;
    if (!writer->Write(chunk)) return grpc::Status(grpc::StatusCode::CANCELLED, "caller went away");
  }
  if (sent != snapshot->bytes) {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE, "the snapshot changed while it was read");
  }
  pb::SnapshotChunk last;
  if (first) {  // an empty file still says what it is
    last.set_version(snapshot->version);
    last.set_total_bytes(0);
  }
  last.set_sha256(sha.HexDigest());
  writer->Write(last);
  return grpc::Status::OK;
}

grpc::Status ReplicationService::GetServerStatus(grpc::ServerContext* context,
                                                 const pb::GetServerStatusRequest*,
                                                 pb::ServerStatus* response) {
  AFFORD_AUTHORIZE(Role::kRobot);
  response->set_role(status_.role);
  response->set_writer(status_.writer);
  const std::shared_ptr<const ServingModels> models = serving_->Current();
  response->set_serving(models != nullptr);
  if (publisher_ != nullptr) response->set_snapshot_version(publisher_->LatestVersion());
  if (models) {
    if (publisher_ == nullptr) {
      response->set_snapshot_version(models->snapshot_version);
      response->set_snapshot_loaded_at(models->loaded_at);
    }
    if (absl::StatusOr<int64_t> count = models->store->CountModels(); count.ok()) {
      response->set_models(*count);
    }
  }
  return grpc::Status::OK;
}

}  // namespace afford
