#include "console/console_server.h"

#include <httplib.h>

#include <cstring>
#include <thread>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "affordance/v1/affordance.pb.h"
#include "console/assets.h"
#include "console/http_listen.h"
#include "console/rpc_bridge.h"
#include "console/streaming_calls.h"

namespace afford {
namespace {

namespace pb = affordance::v1;

void SendError(httplib::Response& response, grpc::StatusCode code, const std::string& message) {
  response.status = HttpStatusFor(code);
  response.set_content(ErrorJson(code, message), "application/json");
}

bool IsLoopbackHost(std::string host) {
  host = absl::AsciiStrToLower(host);
  return host == "localhost" || host == "[::1]" || host == "::1" || absl::StartsWith(host, "127.");
}

// The host part of "HOST:PORT" or "[V6]:PORT".
std::string HostOf(const std::string& host_and_port) {
  if (!host_and_port.empty() && host_and_port.front() == '[') {
    const size_t close = host_and_port.find(']');
    return close == std::string::npos ? host_and_port : host_and_port.substr(0, close + 1);
  }
  return host_and_port.substr(0, host_and_port.find(':'));
}

// Why a request must not be served, or empty: the checks against other sites' pages.
std::string CrossSiteRefusal(const httplib::Request& request, bool loopback) {
  const std::string host = request.get_header_value("Host");
  if (loopback && !IsLoopbackHost(HostOf(host))) {
    return "the console on a loopback address answers only to a loopback Host, not '" + host + "'";
  }
  if (request.has_header("Origin") && request.get_header_value("Origin") != "http://" + host) {
    return "requests from pages of another origin are refused";
  }
  if (request.method == "POST" &&
      !absl::StartsWith(request.get_header_value("Content-Type"), "application/json")) {
    return "the console's API takes application/json";
  }
  return "";
}

template <typename T>
void Append(std::string& out, const T& value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

std::string PackMesh(const pb::ModelMesh& mesh) {
  std::string out;
  const uint32_t vertices = static_cast<uint32_t>(mesh.positions_size() / 3);
  const uint32_t triangles = static_cast<uint32_t>(mesh.triangles_size() / 3);
  const uint32_t labels = static_cast<uint32_t>(mesh.part_labels_size());
  out.reserve(12 + 12 * vertices + 12 * triangles + labels);
  Append(out, vertices);
  Append(out, triangles);
  Append(out, labels);
  for (const float p : mesh.positions()) Append(out, p);
  for (const uint32_t i : mesh.triangles()) Append(out, i);
  for (const int label : mesh.part_labels()) out.push_back(static_cast<char>(label));
  return out;
}

}  // namespace

struct ConsoleServer::Impl {
  Impl(std::shared_ptr<grpc::Channel> channel_in, const ConsoleOptions& options)
      : channel(std::move(channel_in)),
        deadline(options.call_deadline),
        bridge(channel, options.call_deadline) {}
  std::shared_ptr<grpc::Channel> channel;
  std::chrono::seconds deadline;
  RpcBridge bridge;
  httplib::Server http;
  std::thread serving;
};

absl::StatusOr<std::unique_ptr<ConsoleServer>> ConsoleServer::Serve(
    const ConsoleOptions& options, std::shared_ptr<grpc::Channel> channel) {
  auto impl = std::make_unique<Impl>(std::move(channel), options);
  Impl* raw = impl.get();
  httplib::Server& http = impl->http;
  http.set_payload_max_length(options.max_body_bytes);
  http.set_read_timeout(30, 0);
  const int threads = options.threads;
  http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  const bool loopback = IsLoopbackHost(HostOf(options.listen));
  http.set_pre_routing_handler(
      [loopback](const httplib::Request& request, httplib::Response& response) {
        response.set_header("X-Content-Type-Options", "nosniff");
        response.set_header("X-Frame-Options", "DENY");
        response.set_header("Referrer-Policy", "no-referrer");
        response.set_header("Content-Security-Policy",
                            "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; "
                            "script-src 'self'; connect-src 'self'; frame-ancestors 'none'");
        if (const std::string refusal = CrossSiteRefusal(request, loopback); !refusal.empty()) {
          SendError(response, grpc::StatusCode::PERMISSION_DENIED, refusal);
          return httplib::Server::HandlerResponse::Handled;
        }
        return httplib::Server::HandlerResponse::Unhandled;
      });
  auto serve_asset = [](const std::string& path, httplib::Response& response) {
    const ConsoleAsset* asset = FindConsoleAsset(path);
    if (!asset) {
      SendError(response, grpc::StatusCode::NOT_FOUND, "no console page '" + path + "'");
      return;
    }
    response.set_content(asset->body.data(), asset->body.size(), ContentTypeOf(path));
  };
  http.Get("/", [serve_asset](const httplib::Request&, httplib::Response& response) {
    serve_asset("index.html", response);
  });
  http.Get("/favicon.ico",
           [](const httplib::Request&, httplib::Response& response) { response.status = 204; });
  http.Get("/assets/(.+)",
           [serve_asset](const httplib::Request& request, httplib::Response& response) {
             serve_asset(request.matches[1], response);
           });
  // Registered before the unary bridge's route, which would refuse a streaming RPC.
  http.Post("/api/Perception/AnnotateSequence", [raw](const httplib::Request& request,
                                                      httplib::Response& response) {
    absl::StatusOr<std::vector<pb::AnnotateFrameRequest>> requests =
        ParseAnnotationRequests(request.body);
    if (!requests.ok()) {
      SendError(response, grpc::StatusCode::INVALID_ARGUMENT,
                std::string(requests.status().message()));
      return;
    }
    auto frames = std::make_shared<std::vector<pb::AnnotateFrameRequest>>(*std::move(requests));
    const std::string authorization = request.get_header_value("Authorization");
    response.set_header("Cache-Control", "no-store");
    response.set_chunked_content_provider(
        "application/x-ndjson", [raw, frames, authorization](size_t, httplib::DataSink& sink) {
          const grpc::Status status =
              StreamAnnotation(raw->channel, authorization, raw->deadline, *frames,
                               [&sink](const std::string& line) {
                                 return sink.write(line.data(), line.size()) && sink.write("\n", 1);
                               });
          const std::string end =
              "{\"status\": " + ErrorJson(status.error_code(), status.error_message()) + "}\n";
          sink.write(end.data(), end.size());
          sink.done();
          return true;
        });
  });
  http.Post("/api/ModelAdmin/AddModel", [raw](const httplib::Request& request,
                                              httplib::Response& response) {
    absl::StatusOr<MeshUpload> upload = ParseMeshUpload(request.body);
    if (!upload.ok()) {
      SendError(response, grpc::StatusCode::INVALID_ARGUMENT,
                std::string(upload.status().message()));
      return;
    }
    pb::AddModelResponse added;
    const grpc::Status status = UploadMesh(raw->channel, request.get_header_value("Authorization"),
                                           raw->deadline, *upload, &added);
    if (!status.ok()) {
      SendError(response, status.error_code(), status.error_message());
      return;
    }
    response.set_header("Cache-Control", "no-store");
    response.set_content(MessageJson(added), "application/json");
  });
  http.Post("/api/(\\w+)/(\\w+)",
            [raw](const httplib::Request& request, httplib::Response& response) {
              const BridgeReply reply =
                  raw->bridge.CallJson(request.matches[1], request.matches[2], request.body,
                                       request.get_header_value("Authorization"));
              response.status = reply.http_status;
              response.set_header("Cache-Control", "no-store");
              response.set_content(reply.json, "application/json");
            });
  http.Get(
      "/api/mesh/([^/]+)", [raw](const httplib::Request& request, httplib::Response& response) {
        pb::GetModelMeshRequest ask;
        ask.set_name(request.matches[1]);
        pb::ModelMesh mesh;
        const grpc::Status status = raw->bridge.Call("ModelAdmin", "GetModelMesh", ask, &mesh,
                                                     request.get_header_value("Authorization"));
        if (!status.ok()) {
          SendError(response, status.error_code(), status.error_message());
          return;
        }
        response.set_header("Cache-Control", "no-store");
        response.set_content(PackMesh(mesh), "application/octet-stream");
      });
  http.set_error_handler([](const httplib::Request& request, httplib::Response& response) {
    if (!response.body.empty()) return;
    if (response.status == 413) {
      response.set_content(ErrorJson(grpc::StatusCode::RESOURCE_EXHAUSTED,
                                     "the request body is larger than the console takes"),
                           "application/json");
    } else if (response.status == 404) {
      response.set_content(
          ErrorJson(grpc::StatusCode::NOT_FOUND, "no console page '" + request.path + "'"),
          "application/json");
    }
  });
  absl::StatusOr<std::string> bound = BindHttp(http, options.listen, "console");
  if (!bound.ok()) return bound.status();
  impl->serving = std::thread([raw] { raw->http.listen_after_bind(); });
  return std::unique_ptr<ConsoleServer>(new ConsoleServer(std::move(impl), *std::move(bound)));
}

ConsoleServer::ConsoleServer(std::unique_ptr<Impl> impl, std::string address)
    : impl_(std::move(impl)), address_(std::move(address)) {}

ConsoleServer::~ConsoleServer() {
  impl_->http.stop();
  if (impl_->serving.joinable()) impl_->serving.join();
}

const char* ContentTypeOf(std::string_view path) {
  const auto ends_with = [path](std::string_view end) {
    return path.size() >= end.size() && path.substr(path.size() - end.size()) == end;
  };
  if (ends_with(".html")) return "text/html; charset=utf-8";
  if (ends_with(".js")) return "text/javascript";
  if (ends_with(".css")) return "text/css";
  if (ends_with(".png")) return "image/png";
  return "text/plain; charset=utf-8";
}

}  // namespace afford
