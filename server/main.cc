// affordd: the affordance service. Serves ModelAdmin, Perception and Replication
// (affordance.v1), standard health checking (grpc.health.v1) and server reflection on one port;
// as the writer of its own database, or as a read replica of another affordd's.

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <malloc.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "console/console_server.h"
#include "core/logging/log.h"
#include "grpc/health/v1/health.pb.h"
#include "server/access.h"
#include "server/call_observer.h"
#include "server/config.h"
#include "server/grpc_status.h"
#include "server/metrics.h"
#include "server/replica_follower.h"
#include "server/services.h"
#include "server/serving_setup.h"
#include "service/isolated_analysis.h"
#include "service/registration.h"
#include "service/serving_models.h"
#include "service/snapshots.h"

namespace {

using afford::Log;
using afford::LogLevel;

// The bearer token a replica shows the writer: the first line of the file.
absl::StatusOr<std::string> ReadTokenFile(const std::string& path) {
  std::ifstream in(path);
  std::string token;
  if (!in || !std::getline(in, token) || token.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("cannot read a token from '", path, "'"));
  }
  return token;
}

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> WriterCredentials(
    const afford::ServerConfig& config) {
  if (config.replica_tls_ca.empty()) return grpc::InsecureChannelCredentials();
  absl::StatusOr<std::string> ca = afford::ReadCredentialFile(config.replica_tls_ca, "writer's CA");
  if (!ca.ok()) return ca.status();
  grpc::SslCredentialsOptions tls;
  tls.pem_root_certs = *std::move(ca);
  return grpc::SslCredentials(tls);
}

}  // namespace

int main(int argc, char** argv) {
  // One malloc arena per core, not eight: frames are large and come from many threads, and
  // glibc's default keeps each thread's freed frames in its own arena (resident memory grew
  // half again under four robots). MALLOC_ARENA_MAX in the environment still decides.
  if (std::getenv("MALLOC_ARENA_MAX") == nullptr) {
    mallopt(M_ARENA_MAX, static_cast<int>(std::max(2u, std::thread::hardware_concurrency())));
  }
  // A closed stdout or log pipe is not a reason to stop serving.
  signal(SIGPIPE, SIG_IGN);
  // Block the stop signals before anything starts a thread (gRPC starts its own as soon as
  // credentials are made), so that every thread inherits the mask and only our waiter sees
  // them; otherwise SIGTERM kills the process instead of draining it.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  const std::vector<std::string> args(argv + 1, argv + argc);
  absl::StatusOr<afford::ServerConfig> config = afford::ParseServerFlags(args);
  if (!config.ok()) {
    const bool help = config.status().code() == absl::StatusCode::kCancelled;
    (help ? std::cout : std::cerr)
        << (help ? "" : "affordd: ") << config.status().message() << "\n";
    return help ? 0 : 2;
  }
  afford::LogFormat log_format = afford::LogFormat::kText;
  afford::ParseLogFormat(config->log_format, &log_format);  // validated with the flags
  afford::SetLogFormat(log_format);
  for (const std::string& warning : config->warnings) Log(LogLevel::kWarning) << warning;

  afford::AccessOptions access_options;
  if (!config->tokens_path.empty()) {
    absl::StatusOr<std::vector<afford::TokenEntry>> tokens =
        afford::LoadTokenFile(config->tokens_path);
    if (!tokens.ok()) {
      Log(LogLevel::kError) << tokens.status().message();
      return 2;
    }
    access_options.tokens = *std::move(tokens);
  }
  access_options.client_certificates = !config->tls_client_ca_path.empty();
  access_options.roles_from_client_certificate = config->client_cert_roles;
  const afford::AccessPolicy access(access_options);
  // The console is a way in too: the same rule for its address.
  for (const std::string& address : {config->listen, config->console_listen}) {
    if (address.empty()) continue;
    if (const std::string refusal =
            afford::ListenRefusal(address, !access.open(), config->allow_insecure_remote);
        !refusal.empty()) {
      Log(LogLevel::kError) << refusal;
      return 2;
    }
  }
  if (access.open() && !afford::IsLoopbackAddress(config->listen)) {
    Log(LogLevel::kWarning)
        << "listening on " << config->listen
        << " without credentials (--allow-insecure-remote): any caller is admin";
  }
  if (!config->console_listen.empty() && access_options.tokens.empty() &&
      access_options.client_certificates) {
    Log(LogLevel::kError)
        << "--console needs --tokens when clients show certificates "
           "(--tls-client-ca): a browser's calls carry a token, not a certificate";
    return 2;
  }
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      afford::MakeServerCredentials(
          {config->tls_cert_path, config->tls_key_path, config->tls_client_ca_path});
  if (!credentials.ok()) {
    Log(LogLevel::kError) << credentials.status().message();
    return 2;
  }

  // Settings out of range stop the server before it opens (or seeds) a database.
  afford::IsolationOptions isolation;
  isolation.helper_path = afford::ExecutableDir() + "/affordd-analyse";
  isolation.memory_mb = config->analysis_memory_mb;
  isolation.timeout_s = static_cast<int>(std::min<int64_t>(config->analysis_timeout_s, 1 << 30));
  if (absl::Status valid = afford::ValidateIsolationOptions(isolation); !valid.ok()) {
    Log(LogLevel::kError) << valid.message();
    return 2;
  }
  afford::AdmissionLimits admission_limits;
  admission_limits.in_work =
      config->frames_in_work > 0
          ? config->frames_in_work
          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  admission_limits.queued =
      config->frames_queued >= 0 ? config->frames_queued : 2 * admission_limits.in_work;
  if (absl::Status valid = afford::ValidateAdmissionLimits(admission_limits); !valid.ok()) {
    Log(LogLevel::kError) << valid.message();
    return 2;
  }

  // What is served: the writer's own database, or (a replica) copies of the writer's.
  const bool replica = config->replica();
  afford::ServingSource serving;
  std::unique_ptr<afford::SnapshotPublisher> publisher;
  if (!replica) {
    absl::StatusOr<std::shared_ptr<afford::ServingModels>> models =
        afford::OpenWriterModels(*config);
    if (!models.ok()) {
      Log(LogLevel::kError) << models.status().message();
      return 1;
    }
    if (config->db_path != ":memory:") {
      afford::SnapshotOptions snapshots;
      snapshots.dir = config->publish_snapshots.empty() ? config->db_path + ".snapshots"
                                                        : config->publish_snapshots;
      publisher = std::make_unique<afford::SnapshotPublisher>((*models)->store.get(),
                                                              config->db_path, snapshots);
      if (!config->publish_snapshots.empty()) publisher->StartPublishing();
    }
    serving.Swap(*std::move(models));
  }
  afford::ServiceLimits limits;
  limits.max_mesh_bytes = config->max_mesh_mb << 20;
  limits.max_faces = static_cast<size_t>(config->max_faces);
  limits.max_vertices = static_cast<size_t>(config->max_vertices);
  limits.analyser = afford::IsolatedAnalyser(isolation);
  limits.evidence = config->evidence;
  const std::string writer =
      config->replica_of.empty() ? config->snapshots_dir : config->replica_of;
  afford::ModelAdminService admin(&serving, limits, &access, replica ? writer : "");
  afford::FrameAdmission admission(admission_limits);

  std::unique_ptr<afford::ServiceMetrics> metrics;
  if (!config->metrics_listen.empty()) {
    absl::StatusOr<std::unique_ptr<afford::ServiceMetrics>> served = afford::ServiceMetrics::Serve(
        config->metrics_listen,
        [&] { return afford::SampleLiveCounts(serving, admission, publisher.get()); });
    if (!served.ok()) {
      Log(LogLevel::kError) << served.status().message();
      return 1;
    }
    metrics = *std::move(served);
  }
  afford::PerceptionService perception(&serving, &access, &admission,
                                       [&metrics](const afford::FrameTimings& timings) {
                                         if (metrics) metrics->ObserveFrame(timings);
                                       });
  afford::ReplicationService replication(&serving, publisher.get(), &access,
                                         {replica ? "replica" : "writer", replica ? writer : ""});

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  // Linking health.proto's generated code lets reflection describe grpc.health.v1.Health.
  (void)grpc::health::v1::HealthCheckRequest::descriptor();

  grpc::ServerBuilder builder;
  // Every call, once it ends: to the metrics, and to the log as a JSON line.
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> observers;
  observers.push_back(afford::MakeCallObserverFactory([&metrics](const afford::CallRecord& call) {
    if (metrics) metrics->ObserveCall(call);
    if (afford::GetLogFormat() == afford::LogFormat::kJson) {
      Log(call.code == grpc::StatusCode::OK ? LogLevel::kInfo : LogLevel::kWarning)
              .With("request_id", call.request_id)
              .With("method", call.method)
              .With("peer", call.peer)
              .With("code", afford::StatusCodeName(call.code))
              .With("duration_ms", call.duration_s * 1000)
          << "call " << call.method;
    }
  }));
  builder.experimental().SetInterceptorCreators(std::move(observers));
  int port = 0;
  builder.AddListeningPort(config->listen, *credentials, &port);
  builder.SetMaxReceiveMessageSize(static_cast<int>(config->max_message_mb << 20));
  if (config->keepalive_s > 0) {
    // Robots on Wi-Fi drop off without closing: a ping finds out, and frees their calls.
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, config->keepalive_s * 1000);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, config->keepalive_s * 500);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 5000);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 0);
  }
  builder.RegisterService(&admin);
  builder.RegisterService(&perception);
  builder.RegisterService(&replication);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    Log(LogLevel::kError) << "cannot listen on " << config->listen;
    return 1;
  }
  const std::string host = config->listen.substr(0, config->listen.rfind(':'));
  std::cout << "affordd listening on " << host << ":" << port << std::endl;
  if (metrics) std::cout << "affordd metrics on " << metrics->address() << std::endl;

  // The console calls the same RPCs as every client, on the in-process channel: through the
  // same access checks, admission, metrics and call log.
  std::unique_ptr<afford::ConsoleServer> console;
  if (!config->console_listen.empty()) {
    afford::ConsoleOptions console_options;
    console_options.listen = config->console_listen;
    console_options.max_body_bytes = static_cast<size_t>(config->max_message_mb << 20) * 4 / 3;
    grpc::ChannelArguments in_process;
    in_process.SetMaxReceiveMessageSize(-1);
    absl::StatusOr<std::unique_ptr<afford::ConsoleServer>> served =
        afford::ConsoleServer::Serve(console_options, server->InProcessChannel(in_process));
    if (!served.ok()) {
      Log(LogLevel::kError) << served.status().message();
      server->Shutdown();
      return 1;
    }
    console = *std::move(served);
    std::cout << "affordd console on http://" << console->address() << "/" << std::endl;
    if (!afford::IsLoopbackAddress(config->console_listen)) {
      Log(LogLevel::kWarning) << "the console on " << console->address()
                              << " is plain HTTP: tokens cross the network unencrypted; keep it "
                                 "on loopback or put a TLS proxy in front";
    }
  }
  Log() << (replica ? "local copies of the writer's database at " : "model database ")
        << config->db_path;

  // A replica serves nothing until its first copy is in.
  std::unique_ptr<afford::ReplicaFollower> follower;
  if (replica) {
    server->GetHealthCheckService()->SetServingStatus(false);
    afford::FollowerOptions follow;
    follow.writer_address = config->replica_of;
    follow.snapshots_dir = config->snapshots_dir;
    follow.local_db = config->db_path;
    if (!config->replica_token_file.empty()) {
      absl::StatusOr<std::string> token = ReadTokenFile(config->replica_token_file);
      if (!token.ok()) {
        Log(LogLevel::kError) << token.status().message();
        return 2;
      }
      follow.token = *token;
    }
    absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> to_writer =
        WriterCredentials(*config);
    if (!to_writer.ok()) {
      Log(LogLevel::kError) << to_writer.status().message();
      return 2;
    }
    follow.credentials = *to_writer;
    const afford::ServingOptions copy_options = afford::ServingOptionsFor(*config, true);
    follow.on_snapshot = [&, copy_options](const std::string& path, int64_t version) {
      absl::StatusOr<std::shared_ptr<afford::ServingModels>> copy =
          afford::OpenReplicaCopy(path, version, copy_options);
      if (!copy.ok()) return copy.status();
      serving.Swap(*std::move(copy));
      server->GetHealthCheckService()->SetServingStatus(true);
      Log().With("snapshot_version", version) << "serving snapshot " << version << " of " << writer;
      return absl::OkStatus();
    };
    follower = std::make_unique<afford::ReplicaFollower>(std::move(follow));
    follower->Start();
  }

  // Models stored before computed evidence existed get it in the background (the writer).
  std::atomic<bool> stop_filling{false};
  std::thread filler([&] {
    if (replica) return;
    const absl::StatusOr<int> filled =
        afford::FillMissingEvidence(*serving.Current()->store, config->evidence, stop_filling);
    if (!filled.ok()) {
      Log(LogLevel::kError) << "computing missing affordance evidence failed: " << filled.status();
    } else if (*filled > 0) {
      Log() << "computed the affordance evidence of " << *filled
            << " models stored before it existed";
    }
  });

  std::thread stopper([&] {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    Log() << "signal " << signal_number << ", draining for up to " << config->shutdown_grace_s
          << " s";
    server->GetHealthCheckService()->SetServingStatus(false);
    server->Shutdown(std::chrono::system_clock::now() +
                     std::chrono::seconds(config->shutdown_grace_s));
  });
  server->Wait();
  console.reset();
  follower.reset();
  stop_filling = true;
  filler.join();
  stopper.join();
  Log() << "stopped";
  return 0;
}
