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
  int shutdown_grace_s = 10;               // in-flight calls get this long on SIGTERM
  int view_threads = 2;                    // recognition views in the background; 0: none
  EvidenceOptions evidence;  // fill_voxels, fill_small_object_mm, fill_min_liquid_depth_mm
};

// $AFFORDD_DB if set, else $XDG_DATA_HOME/affordd/models.db, else
// ~/.local/share/affordd/models.db.
std::string DefaultDatabasePath();

// Applies "key = value" lines ('#' starts a comment). Keys are the flag names without dashes:
// listen, db, demo_models (true/false), max_mesh_mb, max_message_mb, shutdown_grace_s,
// view_threads, fill_voxels, fill_small_object_mm, fill_min_liquid_depth_mm (the computed
// affordance evidence, core/affordance/computed_evidence.h; out of range is INVALID_ARGUMENT).
absl::Status ApplyConfigText(const std::string& text, ServerConfig& config);

// Parses argv: --config FILE, --listen HOST:PORT, --db PATH, --demo-models / --no-demo-models,
// --max-mesh-mb N, --max-message-mb N, --shutdown-grace-s N, --view-threads N, --fill-voxels N,
// --fill-small-object-mm X, --fill-min-liquid-depth-mm X, --help. A config
// file is applied before the flags, wherever it appears. INVALID_ARGUMENT for unknown or malformed
// flags; CANCELLED after printing --help.
absl::StatusOr<ServerConfig> ParseServerFlags(const std::vector<std::string>& args);

const char* ServerUsage();

}  // namespace afford
