#include "server/call_observer.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>

namespace afford {
namespace {

using grpc::experimental::InterceptionHookPoints;

// Ids unique in this process and unlikely to repeat across restarts: a random prefix drawn
// once, and a counter.
std::string MakeRequestId() {
  static const uint32_t prefix = std::random_device{}();
  static std::atomic<uint64_t> counter{0};
  char id[32];
  std::snprintf(id, sizeof(id), "%08x-%llu", prefix, static_cast<unsigned long long>(++counter));
  return id;
}

class CallObserver final : public grpc::experimental::Interceptor {
 public:
  CallObserver(grpc::experimental::ServerRpcInfo* info, const CallSink* sink)
      : info_(info), sink_(sink), start_(std::chrono::steady_clock::now()) {}

  ~CallObserver() override {
    // A call that ended without a status of ours (the caller went away first).
    if (!reported_) Report(grpc::StatusCode::CANCELLED);
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      const auto* metadata = methods->GetRecvInitialMetadata();
      if (metadata != nullptr) {
        const auto sent = metadata->find("x-request-id");
        if (sent != metadata->end()) {
          request_id_ = UsableRequestId(std::string(sent->second.data(), sent->second.size()));
        }
      }
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      if (request_id_.empty()) request_id_ = MakeRequestId();
      methods->GetSendTrailingMetadata()->emplace("x-request-id", request_id_);
      Report(methods->GetSendStatus().error_code());
    }
    methods->Proceed();
  }

 private:
  void Report(grpc::StatusCode code) {
    reported_ = true;
    if (request_id_.empty()) request_id_ = MakeRequestId();
    CallRecord record;
    record.method = info_->method() != nullptr ? info_->method() : "";
    if (info_->server_context() != nullptr) record.peer = info_->server_context()->peer();
    record.code = code;
    record.duration_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    record.request_id = request_id_;
    (*sink_)(record);
  }

  grpc::experimental::ServerRpcInfo* info_;
  const CallSink* sink_;
  std::chrono::steady_clock::time_point start_;
  std::string request_id_;
  bool reported_ = false;
};

class CallObserverFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit CallObserverFactory(CallSink sink) : sink_(std::move(sink)) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new CallObserver(info, &sink_);
  }

 private:
  CallSink sink_;
};

}  // namespace

std::string UsableRequestId(const std::string& sent) {
  if (sent.empty() || sent.size() > 64) return "";
  for (const char c : sent) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return "";
  }
  return sent;
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> MakeCallObserverFactory(
    CallSink sink) {
  return std::make_unique<CallObserverFactory>(std::move(sink));
}

}  // namespace afford
