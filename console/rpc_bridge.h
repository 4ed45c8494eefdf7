#pragma once
// The console's way to the service: a JSON body becomes the request message of a unary RPC of
// affordance.v1 (ModelAdmin or Perception), the RPC is called on a gRPC channel (affordd's own
// in-process channel), and the answer goes back as JSON. So every action of the page is the
// same RPC a CLI makes, through the same access checks, admission, metrics and call log.
//
// JSON is protobuf's mapping with the proto's field names (snake_case), enums by name, bytes
// as base64, every field printed even when zero; unknown fields are refused.

#include <google/protobuf/message.h>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

namespace afford {

struct BridgeReply {
  int http_status = 200;
  std::string json;  // the answer, or {"code": "NOT_FOUND", "message": "..."}
};

// The HTTP status for a gRPC code (as grpc-gateway maps them: INVALID_ARGUMENT 400,
// UNAUTHENTICATED 401, PERMISSION_DENIED 403, NOT_FOUND 404, RESOURCE_EXHAUSTED 429, ...).
int HttpStatusFor(grpc::StatusCode code);

// A message in the console's JSON (above); empty if it cannot be written.
std::string MessageJson(const google::protobuf::Message& message);

// {"code": "...", "message": "..."}: the body of every error the console answers.
std::string ErrorJson(grpc::StatusCode code, const std::string& message);

class RpcBridge {
 public:
  RpcBridge(std::shared_ptr<grpc::Channel> channel, std::chrono::seconds deadline)
      : channel_(std::move(channel)), deadline_(deadline) {}

  // Calls affordance.v1.<service>/<method> with the request in `json`. `authorization` (the
  // browser's "Bearer TOKEN" header, may be empty) goes on as call metadata. Streaming RPCs,
  // other services and unknown methods are answered 404 without a call.
  BridgeReply CallJson(const std::string& service, const std::string& method,
                       const std::string& json, const std::string& authorization) const;

  // The same call with messages, for endpoints that answer in binary.
  grpc::Status Call(const std::string& service, const std::string& method,
                    const google::protobuf::Message& request, google::protobuf::Message* response,
                    const std::string& authorization) const;

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::chrono::seconds deadline_;
};

}  // namespace afford
