#pragma once
// C++ client library for the affordance service. Depends on the API (proto) only.
// Thread-safe: one client may be shared by threads (gRPC channels are).

#include <grpcpp/grpcpp.h>

#include <functional>
#include <memory>
#include <string>

#include "affordance/v1/affordance.grpc.pb.h"

namespace afford::client {

struct ClientOptions {
  std::string server = "127.0.0.1:50051";
  int deadline_s = 600;          // per call
  size_t chunk_bytes = 1 << 20;  // mesh upload chunk size
  std::string token;             // sent as `authorization: Bearer TOKEN` on every call
  // The connection is pinged every keepalive_s while idle or waiting, and given up when a
  // ping goes unanswered for keepalive_s / 2 more: a robot on Wi-Fi learns within 45 s that
  // its link is gone (affordd accepts pings at any rate).
  int keepalive_s = 30;
  // TLS: any of these set makes the channel TLS. The CA that signed the server's certificate
  // (empty: the system's roots); a client certificate and key for mutual TLS.
  std::string tls_ca_pem, tls_cert_pem, tls_key_pem;
  bool tls = false;
};

// Called during uploads with bytes sent so far and the total.
using ProgressCallback = std::function<void(size_t sent, size_t total)>;

class AffordanceClient {
 public:
  explicit AffordanceClient(ClientOptions options);

  // Streams `mesh_bytes` after `header` in chunks; header.total_bytes is set here.
  grpc::Status AddModel(affordance::v1::MeshHeader header, const std::string& mesh_bytes,
                        affordance::v1::AddModelResponse* response,
                        const ProgressCallback& progress = nullptr);
  grpc::Status ListModels(const std::string& category,
                          affordance::v1::ListModelsResponse* response);
  // `classifier_version` > 0: that version's predictions instead of the serving one's.
  grpc::Status GetModel(const std::string& name, affordance::v1::Model* model,
                        int64_t classifier_version = 0);
  grpc::Status DeleteModel(const std::string& name);
  grpc::Status RenderModel(const affordance::v1::RenderModelRequest& request, std::string* png);
  grpc::Status LabelModel(const affordance::v1::LabelModelRequest& request,
                          affordance::v1::LabelModelResponse* response);
  // Starts a background retrain and returns the queued job at once.
  grpc::Status Retrain(const affordance::v1::RetrainRequest& request, affordance::v1::Job* job);
  grpc::Status GetJob(int64_t id, affordance::v1::Job* job);
  grpc::Status ListJobs(affordance::v1::ListJobsResponse* response);
  grpc::Status CancelJob(int64_t id, affordance::v1::Job* job);
  // Polls the job every `poll_ms` until it has ended; `progress` sees every poll.
  grpc::Status WaitForJob(int64_t id, affordance::v1::Job* job,
                          const std::function<void(const affordance::v1::Job&)>& progress = nullptr,
                          int poll_ms = 250);
  grpc::Status ListClassifierVersions(affordance::v1::ListClassifierVersionsResponse* response);
  grpc::Status GetClassifierVersion(int64_t version, affordance::v1::ClassifierVersion* out);
  grpc::Status RollbackClassifiers(int64_t version, affordance::v1::ClassifierVersion* out);

  // Perception. `deadline_ms` > 0 replaces the client's per-call deadline (a robot wants an
  // answer within a frame or two, not in minutes); the server stops work when it passes.
  grpc::Status Recognize(const affordance::v1::RecognizeRequest& request,
                         affordance::v1::RecognizeResponse* response, int deadline_ms = 0);
  // Streams frames over one call, one in flight at a time: `next` fills the next request
  // (false: no more), `on_result` sees each answer (false: stop early).
  grpc::Status RecognizeStream(
      const std::function<bool(affordance::v1::RecognizeRequest*)>& next,
      const std::function<bool(const affordance::v1::RecognizeResponse&)>& on_result);

  // Part-label images of posed models; refining a model's pose on a depth frame (ICP).
  grpc::Status RenderLabels(const affordance::v1::RenderLabelsRequest& request,
                            affordance::v1::RenderLabelsResponse* response);
  grpc::Status RefinePose(const affordance::v1::RefinePoseRequest& request,
                          affordance::v1::RefinePoseResponse* response);

  // Annotates a sequence over one call, one frame in flight: `next` fills the next request
  // (the first with the setup; false: no more), `on_result` sees each answer (false: stop).
  grpc::Status AnnotateSequence(
      const std::function<bool(affordance::v1::AnnotateFrameRequest*)>& next,
      const std::function<bool(const affordance::v1::AnnotateFrameResponse&)>& on_result);

  // True when the server's health service answers SERVING within `timeout_s`.
  bool WaitUntilServing(int timeout_s);
  // The standard health check (grpc.health.v1) of `service` ("" : the server as a whole):
  // `status` is "SERVING", "NOT_SERVING" or "SERVICE_UNKNOWN".
  grpc::Status Health(const std::string& service, std::string* status);
  // The server's role (writer or replica), the snapshot version it serves, its writer.
  grpc::Status ServerStatus(affordance::v1::ServerStatus* out);

 private:
  std::unique_ptr<grpc::ClientContext> NewContext() const;
  ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<affordance::v1::ModelAdmin::Stub> admin_;
  std::unique_ptr<affordance::v1::Perception::Stub> perception_;
};

// "INVALID_ARGUMENT" for grpc::StatusCode::INVALID_ARGUMENT, and so on.
std::string StatusCodeName(grpc::StatusCode code);

}  // namespace afford::client
