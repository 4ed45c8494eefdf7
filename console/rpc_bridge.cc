#include "console/rpc_bridge.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/util/json_util.h>
#include <grpcpp/generic/generic_stub.h>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"

namespace afford {
namespace {

namespace gp = google::protobuf;

const char* const kServices[] = {"affordance.v1.ModelAdmin", "affordance.v1.Perception"};

// "INVALID_ARGUMENT", ...: the codes are the same numbers in gRPC and absl.
std::string CodeName(grpc::StatusCode code) {
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

// The unary method affordance.v1.<service>/<method>, or null.
const gp::MethodDescriptor* FindUnaryMethod(const std::string& service, const std::string& method) {
  const std::string full = "affordance.v1." + service;
  bool served = false;
  for (const char* name : kServices) served = served || full == name;
  if (!served) return nullptr;
  const gp::ServiceDescriptor* descriptor =
      gp::DescriptorPool::generated_pool()->FindServiceByName(full);
  const gp::MethodDescriptor* found = descriptor ? descriptor->FindMethodByName(method) : nullptr;
  if (!found || found->client_streaming() || found->server_streaming()) return nullptr;
  return found;
}

std::unique_ptr<gp::Message> NewMessage(const gp::Descriptor* type) {
  const gp::Message* prototype = gp::MessageFactory::generated_factory()->GetPrototype(type);
  return std::unique_ptr<gp::Message>(prototype->New());
}

}  // namespace

int HttpStatusFor(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return 200;
    case grpc::StatusCode::CANCELLED:
      return 499;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::OUT_OF_RANGE:
      return 400;
    case grpc::StatusCode::UNAUTHENTICATED:
      return 401;
    case grpc::StatusCode::PERMISSION_DENIED:
      return 403;
    case grpc::StatusCode::NOT_FOUND:
      return 404;
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::ABORTED:
      return 409;
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return 429;
    case grpc::StatusCode::UNIMPLEMENTED:
      return 501;
    case grpc::StatusCode::UNAVAILABLE:
      return 503;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return 504;
    default:
      return 500;
  }
}

std::string MessageJson(const gp::Message& message) {
  gp::util::JsonPrintOptions print;
  print.preserve_proto_field_names = true;
  print.always_print_primitive_fields = true;
  std::string json;
  if (!gp::util::MessageToJsonString(message, &json, print).ok()) json.clear();
  return json;
}

std::string ErrorJson(grpc::StatusCode code, const std::string& message) {
  // A message may quote the caller's bytes, which need not be UTF-8.
  return nlohmann::json{{"code", CodeName(code)}, {"message", message}}.dump(
      -1, ' ', false, nlohmann::json::error_handler_t::replace);
}

grpc::Status RpcBridge::Call(const std::string& service, const std::string& method,
                             const gp::Message& request, gp::Message* response,
                             const std::string& authorization) const {
  std::string bytes;
  if (!request.SerializeToString(&bytes)) {
    return grpc::Status(grpc::StatusCode::INTERNAL, "the request could not be serialised");
  }
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + deadline_);
  if (!authorization.empty()) context.AddMetadata("authorization", authorization);
  grpc::Slice slice(bytes);
  const grpc::ByteBuffer request_buffer(&slice, 1);
  grpc::ByteBuffer response_buffer;
  grpc::CompletionQueue queue;
  grpc::GenericStub stub(channel_);
  std::unique_ptr<grpc::GenericClientAsyncResponseReader> call = stub.PrepareUnaryCall(
      &context, "/affordance.v1." + service + "/" + method, request_buffer, &queue);
  call->StartCall();
  grpc::Status status;
  call->Finish(&response_buffer, &status, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  queue.Next(&tag, &ok);
  queue.Shutdown();
  while (queue.Next(&tag, &ok)) {
  }
  if (!status.ok()) return status;
  std::vector<grpc::Slice> slices;
  if (!response_buffer.Dump(&slices).ok()) {
    return grpc::Status(grpc::StatusCode::INTERNAL, "the answer could not be read");
  }
  std::string answer;
  for (const grpc::Slice& s : slices)
    answer.append(reinterpret_cast<const char*>(s.begin()), s.size());
  if (!response->ParseFromString(answer)) {
    return grpc::Status(grpc::StatusCode::INTERNAL, "the answer could not be parsed");
  }
  return grpc::Status::OK;
}

BridgeReply RpcBridge::CallJson(const std::string& service, const std::string& method,
                                const std::string& json, const std::string& authorization) const {
  const gp::MethodDescriptor* descriptor = FindUnaryMethod(service, method);
  if (!descriptor) {
    return {404, ErrorJson(grpc::StatusCode::NOT_FOUND,
                           "the console calls the unary RPCs of ModelAdmin and Perception; '" +
                               service + "/" + method + "' is not one of them")};
  }
  std::unique_ptr<gp::Message> request = NewMessage(descriptor->input_type());
  gp::util::JsonParseOptions parse;
  parse.ignore_unknown_fields = false;
  if (const gp::util::Status parsed =
          gp::util::JsonStringToMessage(json.empty() ? "{}" : json, request.get(), parse);
      !parsed.ok()) {
    return {400, ErrorJson(grpc::StatusCode::INVALID_ARGUMENT,
                           "the body is not a " + descriptor->input_type()->name() +
                               " in JSON: " + std::string(parsed.message()))};
  }
  std::unique_ptr<gp::Message> response = NewMessage(descriptor->output_type());
  const grpc::Status status = Call(service, method, *request, response.get(), authorization);
  if (!status.ok()) {
    return {HttpStatusFor(status.error_code()),
            ErrorJson(status.error_code(), status.error_message())};
  }
  BridgeReply reply;
  reply.json = MessageJson(*response);
  if (reply.json.empty()) {
    return {500, ErrorJson(grpc::StatusCode::INTERNAL, "the answer could not be written as JSON")};
  }
  return reply;
}

}  // namespace afford
