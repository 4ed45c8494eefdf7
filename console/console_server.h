#pragma once
// The operator console: a web page served over HTTP beside affordd's gRPC port. Static files
// come from the binary (console/assets.h); every action of the page is a POST to
// /api/<Service>/<Method> with the RPC's request in JSON, made by the RpcBridge on affordd's
// in-process channel, so the page holds no state and can do nothing a CLI could not.
//
//   GET  /                         the page (index.html); /assets/... its scripts and styles
//   POST /api/ModelAdmin/GetModel  any unary RPC of ModelAdmin or Perception, JSON in and out
//   POST /api/ModelAdmin/AddModel, /api/Perception/AnnotateSequence  the two streaming calls
//                                  the page makes, each from one body (console/streaming_calls.h)
//   GET  /api/mesh/NAME            GetModelMesh as little-endian binary for the 3D view:
//                                  uint32 vertices, triangles, labels; float32 xyz per vertex;
//                                  uint32 per triangle corner; uint8 part label per vertex
//
// The browser's "Authorization: Bearer TOKEN" goes on to the RPC unchanged. Requests that a
// web page of another site could make are refused: a POST must be application/json, an Origin
// must be this server's, and on a loopback address the Host must be a loopback name (DNS
// rebinding).

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace afford {

struct ConsoleOptions {
  std::string listen;                       // HOST:PORT; port 0 picks one
  size_t max_body_bytes = 96u << 20;        // a request body beyond this is 413
  std::chrono::seconds call_deadline{120};  // of each RPC the page makes
  int threads = 4;                          // requests served at once
};

class ConsoleServer {
 public:
  // Serves the console until destroyed. INVALID_ARGUMENT for a bad address, UNAVAILABLE when
  // it cannot listen there.
  static absl::StatusOr<std::unique_ptr<ConsoleServer>> Serve(
      const ConsoleOptions& options, std::shared_ptr<grpc::Channel> channel);
  ~ConsoleServer();
  ConsoleServer(const ConsoleServer&) = delete;
  ConsoleServer& operator=(const ConsoleServer&) = delete;

  // HOST:PORT as bound.
  const std::string& address() const { return address_; }

 private:
  struct Impl;
  ConsoleServer(std::unique_ptr<Impl> impl, std::string address);
  std::unique_ptr<Impl> impl_;
  std::string address_;
};

}  // namespace afford
