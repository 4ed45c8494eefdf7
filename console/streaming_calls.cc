#include "console/streaming_calls.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "affordance/v1/affordance.grpc.pb.h"
#include "console/rpc_bridge.h"

namespace afford {

namespace pb = affordance::v1;

namespace {

// An AnnotateFrameRequest nests a few levels; a hostile body nests thousands, which would cost
// the JSON reader its stack.
constexpr int kMaxJsonDepth = 32;

// How deep `json`'s arrays and objects nest (brackets inside strings do not count).
int JsonDepth(const std::string& json) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

absl::StatusOr<std::vector<pb::AnnotateFrameRequest>> ParseAnnotationRequests(
    const std::string& json) {
  if (JsonDepth(json) > kMaxJsonDepth) {
    return absl::InvalidArgumentError(absl::StrCat("the body nests deeper than ", kMaxJsonDepth,
                                                   " levels: not AnnotateFrameRequests"));
  }
  const nlohmann::json body = nlohmann::json::parse(json, nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("requests") ||
      !body["requests"].is_array()) {
    return absl::InvalidArgumentError(
        "the body is not {\"requests\": [AnnotateFrameRequest, ...]} in JSON");
  }
  if (body["requests"].empty()) {
    return absl::InvalidArgumentError("no frames to annotate: 'requests' is empty");
  }
  std::vector<pb::AnnotateFrameRequest> requests(body["requests"].size());
  google::protobuf::util::JsonParseOptions strict;
  strict.ignore_unknown_fields = false;
  for (size_t i = 0; i < requests.size(); ++i) {
    if (const auto parsed = google::protobuf::util::JsonStringToMessage(body["requests"][i].dump(),
                                                                        &requests[i], strict);
        !parsed.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "requests[", i,
          "] is not an AnnotateFrameRequest in JSON: ", std::string(parsed.message())));
    }
  }
  return requests;
}

absl::StatusOr<MeshUpload> ParseMeshUpload(const std::string& json) {
  MeshUpload upload;
  if (JsonDepth(json) > kMaxJsonDepth) {
    return absl::InvalidArgumentError(
        absl::StrCat("the body nests deeper than ", kMaxJsonDepth, " levels: not a mesh upload"));
  }
  const nlohmann::json body = nlohmann::json::parse(json, nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("header") ||
      !body.contains("mesh") || !body["mesh"].is_string() || body.size() != 2) {
    return absl::InvalidArgumentError(
        "the body is not {\"header\": MeshHeader, \"mesh\": \"<base64>\"} in JSON");
  }
  google::protobuf::util::JsonParseOptions strict;
  strict.ignore_unknown_fields = false;
  if (const auto parsed = google::protobuf::util::JsonStringToMessage(body["header"].dump(),
                                                                      &upload.header, strict);
      !parsed.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("header is not a MeshHeader in JSON: ", std::string(parsed.message())));
  }
  if (!absl::Base64Unescape(body["mesh"].get_ref<const std::string&>(), &upload.mesh)) {
    return absl::InvalidArgumentError("mesh is not the file's bytes in base64");
  }
  return upload;
}

grpc::Status UploadMesh(const std::shared_ptr<grpc::Channel>& channel,
                        const std::string& authorization, std::chrono::seconds deadline,
                        const MeshUpload& upload, pb::AddModelResponse* response,
                        size_t chunk_bytes) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + deadline);
  if (!authorization.empty()) context.AddMetadata("authorization", authorization);
  std::unique_ptr<pb::ModelAdmin::Stub> stub = pb::ModelAdmin::NewStub(channel);
  std::unique_ptr<grpc::ClientWriter<pb::AddModelRequest>> writer =
      stub->AddModel(&context, response);
  pb::AddModelRequest message;
  *message.mutable_header() = upload.header;
  message.mutable_header()->set_total_bytes(static_cast<int64_t>(upload.mesh.size()));
  bool open = writer->Write(message);
  for (size_t sent = 0; open && sent < upload.mesh.size(); sent += chunk_bytes) {
    message.set_chunk(upload.mesh.substr(sent, chunk_bytes));
    open = writer->Write(message);
  }
  // A server that refused early closed the stream: Finish() carries its reason.
  writer->WritesDone();
  return writer->Finish();
}

grpc::Status StreamAnnotation(const std::shared_ptr<grpc::Channel>& channel,
                              const std::string& authorization, std::chrono::seconds deadline,
                              const std::vector<pb::AnnotateFrameRequest>& requests,
                              const std::function<bool(const std::string&)>& on_answer) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + deadline);
  if (!authorization.empty()) context.AddMetadata("authorization", authorization);
  std::unique_ptr<pb::Perception::Stub> stub = pb::Perception::NewStub(channel);
  auto stream = stub->AnnotateSequence(&context);
  pb::AnnotateFrameResponse answer;
  for (const pb::AnnotateFrameRequest& request : requests) {
    if (!stream->Write(request) || !stream->Read(&answer)) break;
    const std::string line = MessageJson(answer);
    if (line.empty() || !on_answer(line)) {
      context.TryCancel();
      break;
    }
  }
  stream->WritesDone();
  while (stream->Read(&answer)) {
  }
  return stream->Finish();
}

}  // namespace afford
