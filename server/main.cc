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

#include "grpc/health/v1/health.pb.h"
#include "server/access.h"
#include "server/config.h"
#include "server/services.h"
#include "service/affordance_learner.h"
#include "service/isolated_analysis.h"
#include "service/registration.h"
#include "storage/model_store.h"

int main(int argc, char** argv) {
  // One malloc arena per core, not eight: frames are large and come from many threads, and
  // glibc's default keeps each thread's freed frames in its own arena (resident memory grew
  // half again under four robots). MALLOC_ARENA_MAX in the environment still decides.
  if (std::getenv("MALLOC_ARENA_MAX") == nullptr) {
    mallopt(M_ARENA_MAX, static_cast<int>(std::max(2u, std::thread::hardware_concurrency())));
  }
  const std::vector<std::string> args(argv + 1, argv + argc);
  absl::StatusOr<afford::ServerConfig> config = afford::ParseServerFlags(args);
  if (!config.ok()) {
    const bool help = config.status().code() == absl::StatusCode::kCancelled;
    (help ? std::cout : std::cerr)
        << (help ? "" : "affordd: ") << config.status().message() << "\n";
    return help ? 0 : 2;
  }

  afford::AccessOptions access_options;
  if (!config->tokens_path.empty()) {
    absl::StatusOr<std::vector<afford::TokenEntry>> tokens =
        afford::LoadTokenFile(config->tokens_path);
    if (!tokens.ok()) {
      std::cerr << "affordd: " << tokens.status().message() << "\n";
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
    std::cerr << "affordd: " << refusal << "\n";
    return 2;
  }
  if (access.open() && !afford::IsLoopbackAddress(config->listen)) {
    std::cerr << "affordd: WARNING: listening on " << config->listen
              << " without credentials (--allow-insecure-remote): any caller is admin\n";
  }
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      afford::MakeServerCredentials(
          {config->tls_cert_path, config->tls_key_path, config->tls_client_ca_path});
  if (!credentials.ok()) {
    std::cerr << "affordd: " << credentials.status().message() << "\n";
    return 2;
  }

  // Block the stop signals before gRPC starts its threads, so that only our waiter sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  if (config->db_path != ":memory:") {
    const std::filesystem::path parent = std::filesystem::path(config->db_path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  }
  absl::StatusOr<std::unique_ptr<afford::storage::ModelStore>> store =
      afford::storage::OpenSqliteModelStore(config->db_path);
  if (!store.ok()) {
    std::cerr << "affordd: cannot open model database '" << config->db_path
              << "': " << store.status() << "\n";
    return 1;
  }
  if (config->demo_models) {
    absl::StatusOr<int> seeded = afford::SeedDemoModels(**store, config->evidence);
    if (!seeded.ok()) {
      std::cerr << "affordd: seeding demo models failed: " << seeded.status() << "\n";
      return 1;
    }
    if (*seeded > 0) std::cerr << "affordd: registered " << *seeded << " demo models\n";
  }

  afford::PoseDescriptorOptions descriptor_options;
  descriptor_options.evidence = config->evidence;
  afford::AffordanceLearner learner(store->get(), descriptor_options);
  if (absl::Status started = learner.Start(); !started.ok()) {
    std::cerr << "affordd: cannot load the serving classifiers: " << started << "\n";
    return 1;
  }
  if (auto serving = learner.Serving()) {
    std::cerr << "affordd: serving classifier version " << serving->version << "\n";
  }

  afford::ViewOptions view_options;
  view_options.threads = config->view_threads;
  afford::ViewCatalog catalog(store->get(), view_options);
  if (absl::Status started = catalog.Start(); !started.ok()) {
    std::cerr << "affordd: cannot load the recognition views: " << started << "\n";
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
    std::cerr << "affordd: " << valid.message() << "\n";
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
    std::cerr << "affordd: " << valid.message() << "\n";
    return 2;
  }
  afford::FrameAdmission admission(admission_limits);
  afford::PerceptionService perception(store->get(), &catalog, &meshes, &access, &admission);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  // Linking health.proto's generated code lets reflection describe grpc.health.v1.Health.
  (void)grpc::health::v1::HealthCheckRequest::descriptor();

  grpc::ServerBuilder builder;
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
    std::cerr << "affordd: cannot listen on " << config->listen << "\n";
    return 1;
  }
  const std::string host = config->listen.substr(0, config->listen.rfind(':'));
  std::cout << "affordd listening on " << host << ":" << port << std::endl;
  std::cerr << "affordd: model database " << config->db_path << "\n";

  // Models stored before computed evidence existed get it in the background.
  std::atomic<bool> stop_filling{false};
  std::thread filler([&] {
    const absl::StatusOr<int> filled =
        afford::FillMissingEvidence(*store->get(), config->evidence, stop_filling);
    if (!filled.ok()) {
      std::cerr << "affordd: computing missing affordance evidence failed: " << filled.status()
                << "\n";
    } else if (*filled > 0) {
      std::cerr << "affordd: computed the affordance evidence of " << *filled
                << " models stored before it existed\n";
    }
  });

  std::thread stopper([&] {
    int signal_number = 0;
    sigwait(&stop_signals, &signal_number);
    std::cerr << "affordd: signal " << signal_number << ", draining for up to "
              << config->shutdown_grace_s << " s\n";
    server->GetHealthCheckService()->SetServingStatus(false);
    server->Shutdown(std::chrono::system_clock::now() +
                     std::chrono::seconds(config->shutdown_grace_s));
  });
  server->Wait();
  stop_filling = true;
  filler.join();
  stopper.join();
  std::cerr << "affordd: stopped\n";
  return 0;
}
