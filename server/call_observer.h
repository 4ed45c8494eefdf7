#pragma once
// Sees every call the server answers, for the call log and the metrics: a gRPC server
// interceptor that reports each finished call once, with its method, peer, status code,
// duration and request id. The request id is the caller's `x-request-id` metadata when it
// sent a usable one (at most 64 of [A-Za-z0-9._-]), else one made here; it goes back to the
// caller in the trailing metadata `x-request-id`.

#include <grpcpp/grpcpp.h>
#include <grpcpp/support/server_interceptor.h>

#include <functional>
#include <memory>
#include <string>

namespace afford {

struct CallRecord {
  std::string method;  // "/affordance.v1.Perception/Recognize"
  std::string peer;    // "ipv4:127.0.0.1:41234"
  grpc::StatusCode code = grpc::StatusCode::OK;
  double duration_s = 0;
  std::string request_id;
};

using CallSink = std::function<void(const CallRecord&)>;

// `sink` is called from the server's threads, once per call, after the call's work.
std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeCallObserverFactory(
    CallSink sink);

// The request id a caller sent, if usable; empty otherwise.
std::string UsableRequestId(const std::string& sent);

}  // namespace afford
