#include "client/affordance_client.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "absl/status/status.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace afford::client {

namespace pb = ::affordance::v1;

namespace {

// Calls that only read are retried on UNAVAILABLE by gRPC's own retry policy (a replica going
// away behind nginx, which answers its graceful GOAWAY with 502); calls that write never are.
constexpr char kRetryReads[] = R"({"methodConfig": [{
  "name": [{"service": "affordance.v1.Perception", "method": "Recognize"},
           {"service": "affordance.v1.Perception", "method": "RenderLabels"},
           {"service": "affordance.v1.Perception", "method": "RefinePose"},
           {"service": "affordance.v1.ModelAdmin", "method": "ListModels"},
           {"service": "affordance.v1.ModelAdmin", "method": "GetModel"},
           {"service": "affordance.v1.ModelAdmin", "method": "GetModelMesh"},
           {"service": "affordance.v1.ModelAdmin", "method": "RenderModel"},
           {"service": "affordance.v1.ModelAdmin", "method": "GetJob"},
           {"service": "affordance.v1.ModelAdmin", "method": "ListJobs"},
           {"service": "affordance.v1.ModelAdmin", "method": "ListClassifierVersions"},
           {"service": "affordance.v1.ModelAdmin", "method": "GetClassifierVersion"},
           {"service": "grpc.health.v1.Health", "method": "Check"}],
  "retryPolicy": {"maxAttempts": 3, "initialBackoff": "0.05s", "maxBackoff": "0.5s",
                  "backoffMultiplier": 2, "retryableStatusCodes": ["UNAVAILABLE"]}}]})";

}  // namespace

AffordanceClient::AffordanceClient(ClientOptions options) : options_(std::move(options)) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  const int keepalive_s = std::max(options_.keepalive_s, 1);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, keepalive_s * 1000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, keepalive_s * 500);
  args.SetServiceConfigJSON(kRetryReads);
  // A frame must be kept whole to be sent again.
  args.SetInt(GRPC_ARG_PER_RPC_RETRY_BUFFER_SIZE, 256 << 20);
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (options_.tls || !options_.tls_ca_pem.empty() || !options_.tls_cert_pem.empty()) {
    grpc::SslCredentialsOptions tls;
    tls.pem_root_certs = options_.tls_ca_pem;
    tls.pem_cert_chain = options_.tls_cert_pem;
    tls.pem_private_key = options_.tls_key_pem;
    credentials = grpc::SslCredentials(tls);
  }
  channel_ = grpc::CreateCustomChannel(options_.server, credentials, args);
  admin_ = pb::ModelAdmin::NewStub(channel_);
  perception_ = pb::Perception::NewStub(channel_);
}

namespace {

// gRPC's own words for a request above the server's receive limit, in the service's: which
// limit, and the flag that sets it.
grpc::Status InServiceWords(grpc::Status status) {
  if (status.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED ||
      status.error_message().find("larger than max") == std::string::npos) {
    return status;
  }
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      "the request is larger than the server accepts (" + status.error_message() +
                          "); the limit is affordd's --max-message-mb (default 64): send a "
                          "smaller frame or start the server with a larger limit");
}

}  // namespace

grpc::Status AffordanceClient::Recognize(const pb::RecognizeRequest& request,
                                         pb::RecognizeResponse* response, int deadline_ms) {
  auto context = NewContext();
  if (deadline_ms > 0) {
    context->set_deadline(std::chrono::system_clock::now() +
                          std::chrono::milliseconds(deadline_ms));
  }
  return InServiceWords(perception_->Recognize(context.get(), request, response));
}

grpc::Status AffordanceClient::RenderLabels(const pb::RenderLabelsRequest& request,
                                            pb::RenderLabelsResponse* response) {
  return InServiceWords(perception_->RenderLabels(NewContext().get(), request, response));
}

grpc::Status AffordanceClient::RefinePose(const pb::RefinePoseRequest& request,
                                          pb::RefinePoseResponse* response) {
  return InServiceWords(perception_->RefinePose(NewContext().get(), request, response));
}

namespace {

// One request, then its answer, until `next` or `on_result` says stop or the server ends it.
template <typename Request, typename Response, typename Stream>
grpc::Status Lockstep(Stream& stream, const std::function<bool(Request*)>& next,
                      const std::function<bool(const Response&)>& on_result) {
  Request request;
  Response response;
  while (true) {
    request.Clear();
    if (!next(&request)) break;
    if (!stream->Write(request)) break;  // the server ended the call: Finish says why
    if (!stream->Read(&response)) break;
    if (!on_result(response)) break;
  }
  stream->WritesDone();
  while (stream->Read(&response)) {
  }
  return stream->Finish();
}

}  // namespace

grpc::Status AffordanceClient::RecognizeStream(
    const std::function<bool(pb::RecognizeRequest*)>& next,
    const std::function<bool(const pb::RecognizeResponse&)>& on_result) {
  auto context = NewContext();
  auto stream = perception_->RecognizeStream(context.get());
  return InServiceWords(Lockstep(stream, next, on_result));
}

grpc::Status AffordanceClient::AnnotateSequence(
    const std::function<bool(pb::AnnotateFrameRequest*)>& next,
    const std::function<bool(const pb::AnnotateFrameResponse&)>& on_result) {
  auto context = NewContext();
  auto stream = perception_->AnnotateSequence(context.get());
  return InServiceWords(Lockstep(stream, next, on_result));
}

std::unique_ptr<grpc::ClientContext> AffordanceClient::NewContext() const {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() +
                        std::chrono::seconds(options_.deadline_s));
  if (!options_.token.empty()) context->AddMetadata("authorization", "Bearer " + options_.token);
  return context;
}

grpc::Status AffordanceClient::AddModel(pb::MeshHeader header, const std::string& mesh_bytes,
                                        pb::AddModelResponse* response,
                                        const ProgressCallback& progress) {
  auto context = NewContext();
  std::unique_ptr<grpc::ClientWriter<pb::AddModelRequest>> writer =
      admin_->AddModel(context.get(), response);
  header.set_total_bytes(static_cast<int64_t>(mesh_bytes.size()));
  pb::AddModelRequest message;
  *message.mutable_header() = header;
  bool open = writer->Write(message);
  for (size_t sent = 0; open && sent < mesh_bytes.size();) {
    const size_t n = std::min(options_.chunk_bytes, mesh_bytes.size() - sent);
    message.set_chunk(mesh_bytes.substr(sent, n));
    open = writer->Write(message);
    sent += n;
    if (progress) progress(sent, mesh_bytes.size());
  }
  // A server that rejected early closes the stream: Finish() carries its reason.
  writer->WritesDone();
  return writer->Finish();
}

grpc::Status AffordanceClient::ListModels(const std::string& category,
                                          pb::ListModelsResponse* response) {
  pb::ListModelsRequest request;
  request.set_category(category);
  return admin_->ListModels(NewContext().get(), request, response);
}

grpc::Status AffordanceClient::GetModel(const std::string& name, pb::Model* model,
                                        int64_t classifier_version) {
  pb::GetModelRequest request;
  request.set_name(name);
  if (classifier_version > 0) request.set_classifier_version(classifier_version);
  return admin_->GetModel(NewContext().get(), request, model);
}

grpc::Status AffordanceClient::DeleteModel(const std::string& name) {
  pb::DeleteModelRequest request;
  request.set_name(name);
  pb::DeleteModelResponse response;
  return admin_->DeleteModel(NewContext().get(), request, &response);
}

grpc::Status AffordanceClient::RenderModel(const pb::RenderModelRequest& request,
                                           std::string* png) {
  pb::RenderModelResponse response;
  grpc::Status status = admin_->RenderModel(NewContext().get(), request, &response);
  if (status.ok()) *png = std::move(*response.mutable_png());
  return status;
}

grpc::Status AffordanceClient::LabelModel(const pb::LabelModelRequest& request,
                                          pb::LabelModelResponse* response) {
  return admin_->LabelModel(NewContext().get(), request, response);
}

grpc::Status AffordanceClient::Retrain(const pb::RetrainRequest& request, pb::Job* job) {
  return admin_->Retrain(NewContext().get(), request, job);
}

grpc::Status AffordanceClient::GetJob(int64_t id, pb::Job* job) {
  pb::GetJobRequest request;
  request.set_id(id);
  return admin_->GetJob(NewContext().get(), request, job);
}

grpc::Status AffordanceClient::ListJobs(pb::ListJobsResponse* response) {
  return admin_->ListJobs(NewContext().get(), pb::ListJobsRequest(), response);
}

grpc::Status AffordanceClient::CancelJob(int64_t id, pb::Job* job) {
  pb::CancelJobRequest request;
  request.set_id(id);
  return admin_->CancelJob(NewContext().get(), request, job);
}

grpc::Status AffordanceClient::WaitForJob(int64_t id, pb::Job* job,
                                          const std::function<void(const pb::Job&)>& progress,
                                          int poll_ms) {
  while (true) {
    grpc::Status status = GetJob(id, job);
    if (!status.ok()) return status;
    if (progress) progress(*job);
    if (job->state() != pb::QUEUED && job->state() != pb::RUNNING) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

grpc::Status AffordanceClient::ListClassifierVersions(
    pb::ListClassifierVersionsResponse* response) {
  return admin_->ListClassifierVersions(NewContext().get(), pb::ListClassifierVersionsRequest(),
                                        response);
}

grpc::Status AffordanceClient::GetClassifierVersion(int64_t version, pb::ClassifierVersion* out) {
  pb::GetClassifierVersionRequest request;
  request.set_version(version);
  return admin_->GetClassifierVersion(NewContext().get(), request, out);
}

grpc::Status AffordanceClient::RollbackClassifiers(int64_t version, pb::ClassifierVersion* out) {
  pb::RollbackClassifiersRequest request;
  request.set_version(version);
  return admin_->RollbackClassifiers(NewContext().get(), request, out);
}

bool AffordanceClient::WaitUntilServing(int timeout_s) {
  const auto deadline = std::chrono::system_clock::now() + std::chrono::seconds(timeout_s);
  return channel_->WaitForConnected(deadline);
}

grpc::Status AffordanceClient::Health(const std::string& service, std::string* status) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status answer = health->Check(NewContext().get(), request, &response);
  if (answer.ok()) {
    *status = grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
  }
  return answer;
}

grpc::Status AffordanceClient::ServerStatus(pb::ServerStatus* out) {
  auto replication = pb::Replication::NewStub(channel_);
  return replication->GetServerStatus(NewContext().get(), pb::GetServerStatusRequest(), out);
}

std::string StatusCodeName(grpc::StatusCode code) {
  // The codes are the same numbers in gRPC and absl, by design of both.
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

}  // namespace afford::client
