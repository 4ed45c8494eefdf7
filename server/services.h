#pragma once
// The gRPC services: thin adapters that check the request, call registration/storage/core and
// translate the Status. Every RPC first checks the caller's role (server/access.h).
// Thread-safe: the store is. Each call works on the ServingModels current when it began (a
// replica swaps in a new copy of the writer's database while calls go on).

#include <atomic>
#include <functional>
#include <memory>

#include "affordance/v1/affordance.grpc.pb.h"
#include "server/access.h"
#include "service/affordance_learner.h"
#include "service/frame_admission.h"
#include "service/model_meshes.h"
#include "service/model_records.h"
#include "service/recognition.h"
#include "service/registration.h"
#include "service/serving_models.h"
#include "service/snapshots.h"
#include "service/view_catalog.h"
#include "storage/model_store.h"

namespace afford {

struct ServiceLimits {
  int64_t max_mesh_bytes = 512ll << 20;  // an upload beyond this is RESOURCE_EXHAUSTED
  size_t max_faces = 20'000'000;
  size_t max_vertices = 20'000'000;
  EvidenceOptions evidence;
  UploadAnalyser analyser;          // empty: in this process
  int max_concurrent_analyses = 2;  // more uploads at once are RESOURCE_EXHAUSTED
};

class ModelAdminService final : public affordance::v1::ModelAdmin::Service {
 public:
  // `writer` non-empty: this server is a read replica of it, and the calls that write are
  // FAILED_PRECONDITION naming it.
  ModelAdminService(const ServingSource* serving, ServiceLimits limits, const AccessPolicy* access,
                    std::string writer = "")
      : serving_(serving), limits_(limits), access_(access), writer_(std::move(writer)) {}

  grpc::Status AddModel(grpc::ServerContext* context,
                        grpc::ServerReader<affordance::v1::AddModelRequest>* reader,
                        affordance::v1::AddModelResponse* response) override;
  grpc::Status ListModels(grpc::ServerContext* context,
                          const affordance::v1::ListModelsRequest* request,
                          affordance::v1::ListModelsResponse* response) override;
  grpc::Status GetModel(grpc::ServerContext* context,
                        const affordance::v1::GetModelRequest* request,
                        affordance::v1::Model* response) override;
  grpc::Status DeleteModel(grpc::ServerContext* context,
                           const affordance::v1::DeleteModelRequest* request,
                           affordance::v1::DeleteModelResponse* response) override;
  grpc::Status GetModelMesh(grpc::ServerContext* context,
                            const affordance::v1::GetModelMeshRequest* request,
                            affordance::v1::ModelMesh* response) override;
  grpc::Status RenderModel(grpc::ServerContext* context,
                           const affordance::v1::RenderModelRequest* request,
                           affordance::v1::RenderModelResponse* response) override;
  // Affordance learning: labels, background retraining, classifier versions.
  grpc::Status LabelModel(grpc::ServerContext*, const affordance::v1::LabelModelRequest*,
                          affordance::v1::LabelModelResponse*) override;
  grpc::Status Retrain(grpc::ServerContext*, const affordance::v1::RetrainRequest*,
                       affordance::v1::Job*) override;
  grpc::Status GetJob(grpc::ServerContext*, const affordance::v1::GetJobRequest*,
                      affordance::v1::Job*) override;
  grpc::Status ListJobs(grpc::ServerContext*, const affordance::v1::ListJobsRequest*,
                        affordance::v1::ListJobsResponse*) override;
  grpc::Status CancelJob(grpc::ServerContext*, const affordance::v1::CancelJobRequest*,
                         affordance::v1::Job*) override;
  grpc::Status ListClassifierVersions(grpc::ServerContext*,
                                      const affordance::v1::ListClassifierVersionsRequest*,
                                      affordance::v1::ListClassifierVersionsResponse*) override;
  grpc::Status GetClassifierVersion(grpc::ServerContext*,
                                    const affordance::v1::GetClassifierVersionRequest*,
                                    affordance::v1::ClassifierVersion*) override;
  grpc::Status RollbackClassifiers(grpc::ServerContext*,
                                   const affordance::v1::RollbackClassifiersRequest*,
                                   affordance::v1::ClassifierVersion*) override;

 private:
  const ServingSource* serving_;
  ServiceLimits limits_;
  const AccessPolicy* access_;
  const std::string writer_;
  std::atomic<int> analyses_in_flight_{0};
};

// Recognition in depth frames (server/recognition), part-label images (server/label_images)
// and pose refinement.
class PerceptionService final : public affordance::v1::Perception::Service {
 public:
  // `on_frame`, if set, sees the stage timings of every frame recognised (for the metrics).
  PerceptionService(const ServingSource* serving, const AccessPolicy* access,
                    FrameAdmission* admission,
                    std::function<void(const FrameTimings&)> on_frame = {})
      : serving_(serving), access_(access), admission_(admission), on_frame_(std::move(on_frame)) {}

  grpc::Status Recognize(grpc::ServerContext* context,
                         const affordance::v1::RecognizeRequest* request,
                         affordance::v1::RecognizeResponse* response) override;
  grpc::Status RecognizeStream(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<affordance::v1::RecognizeResponse, affordance::v1::RecognizeRequest>*
          stream) override;
  grpc::Status RenderLabels(grpc::ServerContext* context,
                            const affordance::v1::RenderLabelsRequest* request,
                            affordance::v1::RenderLabelsResponse* response) override;
  grpc::Status RefinePose(grpc::ServerContext* context,
                          const affordance::v1::RefinePoseRequest* request,
                          affordance::v1::RefinePoseResponse* response) override;
  grpc::Status AnnotateSequence(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<affordance::v1::AnnotateFrameResponse,
                               affordance::v1::AnnotateFrameRequest>* stream) override;

 private:
  grpc::Status RecognizeOne(grpc::ServerContext* context,
                            const affordance::v1::RecognizeRequest& request,
                            affordance::v1::RecognizeResponse* response);
  // A slot among the frames in work for one frame of this call (recognised, refined, annotated
  // or rendered), or why there is none: RESOURCE_EXHAUSTED with a retry hint in the trailing
  // metadata when the queue is full, or the call's deadline or cancellation.
  absl::StatusOr<FrameAdmission::Ticket> AdmitFrame(grpc::ServerContext* context) const;
  const ServingSource* serving_;
  const AccessPolicy* access_;
  FrameAdmission* admission_;  // bounds the frames in work and waiting
  std::function<void(const FrameTimings&)> on_frame_;
};

// The writer's snapshots for read replicas, and every server's role and snapshot version.
class ReplicationService final : public affordance::v1::Replication::Service {
 public:
  struct Status {
    std::string role;    // "writer" or "replica"
    std::string writer;  // a replica's source
  };
  // `publisher` null: a replica (GetSnapshot is FAILED_PRECONDITION).
  ReplicationService(const ServingSource* serving, SnapshotPublisher* publisher,
                     const AccessPolicy* access, Status status)
      : serving_(serving), publisher_(publisher), access_(access), status_(std::move(status)) {}

  grpc::Status GetSnapshot(grpc::ServerContext* context,
                           const affordance::v1::GetSnapshotRequest* request,
                           grpc::ServerWriter<affordance::v1::SnapshotChunk>* writer) override;
  grpc::Status GetServerStatus(grpc::ServerContext* context,
                               const affordance::v1::GetServerStatusRequest* request,
                               affordance::v1::ServerStatus* response) override;

 private:
  const ServingSource* serving_;
  SnapshotPublisher* publisher_;
  const AccessPolicy* access_;
  const Status status_;
};

}  // namespace afford
