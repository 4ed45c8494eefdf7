#pragma once
// affordd's configuration: defaults, then a config file, then command-line flags.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/affordance/computed_evidence.h"

namespace afford {

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";  // port 0 picks a free port
  std::string db_path;                     // empty: DefaultDatabasePath()
  bool demo_models = true;                 // seed the demo models into a new database
  int64_t max_mesh_mb = 512;               // largest mesh upload
  int64_t max_message_mb = 64;             // gRPC receive limit per message
  int64_t max_faces = 2'000'000;           // of an uploaded mesh, after triangulation
  int64_t max_vertices = 6'000'000;        // as the file gives them (an STL has 3 per face)
  int64_t analysis_memory_mb = 4096;       // address space of the child that parses a mesh
  int64_t analysis_timeout_s = 300;        // its wall-clock limit
  int shutdown_grace_s = 10;               // in-flight calls get this long on SIGTERM
  int view_threads = 2;                    // recognition views in the background; 0: none
  int frames_in_work = 0;                  // frames recognised at once; 0: the cores
  int frames_queued = -1;                  // frames waiting for a slot; -1: twice frames_in_work
  int keepalive_s = 20;                    // ping idle connections this often (0: never)
  EvidenceOptions evidence;  // fill_voxels, fill_small_object_mm, fill_min_liquid_depth_mm
  // Access (server/access.h): a tokens file, TLS, mutual TLS.
  std::string tokens_path;             // lines "admin SHA256HEX" / "robot SHA256HEX"
  std::string tls_cert_path;           // PEM certificate chain of the server
  std::string tls_key_path;            // its PEM private key
  std::string tls_client_ca_path;      // clients must present a certificate this CA signed
  bool client_cert_roles = false;      // the client certificate's OU (admin/robot) is its role
  bool allow_insecure_remote = false;  // listen beyond loopback without credentials
  // Observability (server/metrics.h, core/logging/log.h).
  std::string metrics_listen;       // HOST:PORT of the Prometheus endpoint; empty: none
  std::string log_format = "text";  // "text" or "json" (one object a line)
  // The operator console (console/console_server.h): a web page on its own HTTP port.
  std::string console_listen;  // HOST:PORT; empty: none
  // Read replicas (docs/operations.md): a replica serves copies of a writer's database.
  std::string replica_of;          // HOST:PORT of the writer (Replication RPC)
  std::string snapshots_dir;       // or the directory a writer publishes snapshots to
  std::string publish_snapshots;   // a writer: publish every change to this directory too
  std::string replica_token_file;  // a replica: the bearer token it shows the writer
  std::string replica_tls_ca;      // a replica: the writer serves TLS signed by this CA
  bool replica() const { return !replica_of.empty() || !snapshots_dir.empty(); }
  std::vector<std::string> warnings;  // about the configuration, for the log once it is set up
};

// Every key of the config file (and of $AFFORDD_*), in the order deploy/affordd.toml documents.
const std::vector<std::string>& ConfigKeys();

// $AFFORDD_DB if set, else $XDG_DATA_HOME/affordd/models.db, else
// ~/.local/share/affordd/models.db.
std::string DefaultDatabasePath();

// Applies a TOML file of top-level keys ('#' starts a comment; strings quoted). A file of
// the older unquoted "key = value" lines is still read, with a warning in `config.warnings`.
// Unknown keys and bad values are INVALID_ARGUMENT naming the line. Keys are the flag names
// with '_' for '-':
// listen, db, demo_models (true/false), max_mesh_mb, max_message_mb, max_faces, max_vertices,
// analysis_memory_mb, analysis_timeout_s, frames_in_work, frames_queued, keepalive_s,
// shutdown_grace_s,
// view_threads, fill_voxels, fill_small_object_mm, fill_min_liquid_depth_mm (the computed
// affordance evidence, core/affordance/computed_evidence.h; out of range is INVALID_ARGUMENT),
// tokens, tls_cert, tls_key, tls_client_ca, client_cert_roles and allow_insecure_remote
// (true/false), metrics (HOST:PORT), log_format (text/json), console (HOST:PORT), replica_of,
// snapshots,
// publish_snapshots, replica_token_file and replica_tls_ca.
absl::Status ApplyConfigText(const std::string& text, ServerConfig& config);

// Parses argv: --config FILE, --listen HOST:PORT, --db PATH, --demo-models / --no-demo-models,
// --max-mesh-mb N, --max-message-mb N, --max-faces N, --max-vertices N, --analysis-memory-mb N,
// --analysis-timeout-s N, --frames-in-work N, --frames-queued N, --keepalive-s N,
// --shutdown-grace-s N, --view-threads N, --fill-voxels N,
// --fill-small-object-mm X, --fill-min-liquid-depth-mm X, --tokens FILE, --tls-cert FILE,
// --tls-key FILE, --tls-client-ca FILE, --client-cert-roles, --allow-insecure-remote,
// --metrics HOST:PORT, --log-format text|json, --console HOST:PORT, --replica-of HOST:PORT,
// --snapshots DIR,
// --publish-snapshots DIR, --replica-token-file FILE, --replica-tls-ca FILE, --help. Precedence:
// defaults, the config file, $AFFORDD_* variables, flags. TLS settings that do not go together (a
// key without a certificate, ...) are INVALID_ARGUMENT. A config file is applied before the flags,
// wherever it appears. INVALID_ARGUMENT for unknown or malformed flags; CANCELLED after printing
// --help.
absl::StatusOr<ServerConfig> ParseServerFlags(const std::vector<std::string>& args);
// The same with the environment given (entries "NAME=value"): every key can be set as
// $AFFORDD_<KEY> (upper case, e.g. AFFORDD_LISTEN, AFFORDD_MAX_MESH_MB), above the config file
// and below the flags; an unknown AFFORDD_ name is INVALID_ARGUMENT.
absl::StatusOr<ServerConfig> ParseServerFlags(const std::vector<std::string>& args,
                                              const std::vector<std::string>& environment);

// Applies the AFFORDD_* entries of `environment` to `config`.
absl::Status ApplyEnvironment(const std::vector<std::string>& environment, ServerConfig& config);

const char* ServerUsage();

}  // namespace afford
