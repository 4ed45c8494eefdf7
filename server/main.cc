// affordd: the affordance service. Serves ModelAdmin and Perception (affordance.v1), standard
// health checking (grpc.health.v1) and server reflection on one port.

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
#include <iostream>
#include <thread>

#include "core/logging/log.h"
#include "grpc/health/v1/health.pb.h"
#include "server/access.h"
#include "server/call_observer.h"
#include "server/config.h"
#include "server/grpc_status.h"
#include "server/metrics.h"
#include "server/services.h"
#include "service/affordance_learner.h"
#include "service/isolated_analysis.h"
#include "service/registration.h"
#include "storage/model_store.h"

namespace {

using afford::Log;
using afford::LogLevel;

// The gauges of the metrics endpoint, read when it is scraped.
afford::LiveCounts SampleLiveCounts(afford::storage::ModelStore& store,
                                    const afford::ViewCatalog& catalog,
                                    const afford::AffordanceLearner& learner,
                                    const afford::FrameAdmission& admission) {
  afford::LiveCounts counts;
  const afford::AdmissionCounts frames = admission.Counts();
  counts.frames_in_flight = frames.in_work;
  counts.frames_queued = frames.queued;
  counts.frames_refused = frames.rejected;
  if (absl::StatusOr<int64_t> models = store.CountModels(); models.ok()) counts.models = *models;
  if (const auto not_ready = catalog.NotReady()) {
    for (const std::string& name : *not_ready)
      counts.views_pending += catalog.StateOf(name) == "pending";
  }
  if (const auto serving = learner.Serving()) counts.serving_classifier_version = serving->version;
  if (absl::StatusOr<std::vector<afford::storage::JobRecord>> jobs = store.ListJobs(); jobs.ok()) {
    for (const afford::storage::JobRecord& job : *jobs) {
      counts.jobs_queued += job.state == "queued";
      counts.jobs_running += job.state == "running";
    }
  }
  return counts;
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
  if (const std::string refusal =
          afford::ListenRefusal(config->listen, !access.open(), config->allow_insecure_remote);
      !refusal.empty()) {
    Log(LogLevel::kError) << refusal;
    return 2;
  }
  if (access.open() && !afford::IsLoopbackAddress(config->listen)) {
    Log(LogLevel::kWarning)
        << "listening on " << config->listen
        << " without credentials (--allow-insecure-remote): any caller is admin";
  }
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      afford::MakeServerCredentials(
          {config->tls_cert_path, config->tls_key_path, config->tls_client_ca_path});
  if (!credentials.ok()) {
    Log(LogLevel::kError) << credentials.status().message();
    return 2;
  }

  if (config->db_path != ":memory:") {
    const std::filesystem::path parent = std::filesystem::path(config->db_path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  }
  absl::StatusOr<std::unique_ptr<afford::storage::ModelStore>> store =
      afford::storage::OpenSqliteModelStore(config->db_path);
  if (!store.ok()) {
    Log(LogLevel::kError) << "cannot open model database '" << config->db_path
                          << "': " << store.status();
    return 1;
  }
  if (config->demo_models) {
    absl::StatusOr<int> seeded = afford::SeedDemoModels(**store, config->evidence);
    if (!seeded.ok()) {
      Log(LogLevel::kError) << "seeding demo models failed: " << seeded.status();
      return 1;
    }
    if (*seeded > 0) Log() << "registered " << *seeded << " demo models";
  }

  afford::PoseDescriptorOptions descriptor_options;
  descriptor_options.evidence = config->evidence;
  afford::AffordanceLearner learner(store->get(), descriptor_options);
  if (absl::Status started = learner.Start(); !started.ok()) {
    Log(LogLevel::kError) << "cannot load the serving classifiers: " << started;
    return 1;
  }
  if (auto serving = learner.Serving()) {
    Log() << "serving classifier version " << serving->version;
  }

  afford::ViewOptions view_options;
  view_options.threads = config->view_threads;
  afford::ViewCatalog catalog(store->get(), view_options);
  if (absl::Status started = catalog.Start(); !started.ok()) {
    Log(LogLevel::kError) << "cannot load the recognition views: " << started;
    return 1;
  }
  afford::ServiceLimits limits;
  limits.max_mesh_bytes = config->max_mesh_mb << 20;
  limits.max_faces = static_cast<size_t>(config->max_faces);
  limits.max_vertices = static_cast<size_t>(config->max_vertices);
  afford::IsolationOptions isolation;
  isolation.helper_path = afford::ExecutableDir() + "/affordd-analyse";
  isolation.memory_mb = config->analysis_memory_mb;
  isolation.timeout_s = static_cast<int>(std::min<int64_t>(config->analysis_timeout_s, 1 << 30));
  if (absl::Status valid = afford::ValidateIsolationOptions(isolation); !valid.ok()) {
    Log(LogLevel::kError) << valid.message();
    return 2;
  }
  limits.analyser = afford::IsolatedAnalyser(isolation);
  limits.evidence = config->evidence;
  afford::ModelMeshes meshes(store->get());
  afford::ModelAdminService admin(store->get(), &learner, &catalog, &meshes, limits, &access);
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
  afford::FrameAdmission admission(admission_limits);

  std::unique_ptr<afford::ServiceMetrics> metrics;
  if (!config->metrics_listen.empty()) {
    absl::StatusOr<std::unique_ptr<afford::ServiceMetrics>> served = afford::ServiceMetrics::Serve(
        config->metrics_listen,
        [&] { return SampleLiveCounts(*store->get(), catalog, learner, admission); });
    if (!served.ok()) {
      Log(LogLevel::kError) << served.status().message();
      return 1;
    }
    metrics = *std::move(served);
  }
  afford::PerceptionService perception(store->get(), &catalog, &meshes, &access, &admission,
                                       [&metrics](const afford::FrameTimings& timings) {
                                         if (metrics) metrics->ObserveFrame(timings);
                                       });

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
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    Log(LogLevel::kError) << "cannot listen on " << config->listen;
    return 1;
  }
  const std::string host = config->listen.substr(0, config->listen.rfind(':'));
  std::cout << "affordd listening on " << host << ":" << port << std::endl;
  if (metrics) std::cout << "affordd metrics on " << metrics->address() << std::endl;
  Log() << "model database " << config->db_path;

  // Models stored before computed evidence existed get it in the background.
  std::atomic<bool> stop_filling{false};
  std::thread filler([&] {
    const absl::StatusOr<int> filled =
        afford::FillMissingEvidence(*store->get(), config->evidence, stop_filling);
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
  stop_filling = true;
  filler.join();
  stopper.join();
  Log() << "stopped";
  return 0;
}
