#pragma once
// The model database: registered meshes with their mass properties and stable poses.
// Implementations are thread-safe; every mutating call is one transaction (all or nothing).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"

namespace afford::storage {

struct StablePoseRecord {
  int index = 0;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double probability = 0;
  double tipping_angle_rad = 0;
  double stability_margin_m = 0;
  double com_height_m = 0;
  double support_area_m2 = 0;
  Eigen::Matrix4d table_from_model = Eigen::Matrix4d::Identity();
  std::vector<Eigen::Vector3d> support_polygon;
};

struct ModelRecord {
  int64_t id = 0;             // assigned by the store
  std::string name;
  std::string category;
  std::string created_at;     // ISO 8601 UTC, assigned by the store
  std::string mesh_format;
  std::string mesh_bytes;     // the original file; empty unless asked for
  int64_t mesh_size = 0;      // bytes of the original file
  std::string mesh_sha256;
  double scale_to_m = 1.0;
  std::string up_axis = "+Z";
  int vertex_count = 0;
  int face_count = 0;
  bool watertight = false;
  double volume_m3 = 0;
  double hull_volume_m3 = 0;
  double surface_area_m2 = 0;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  std::string center_of_mass_method;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  std::vector<std::string> warnings;
  int stable_pose_count = 0;  // filled by List and Get
  std::vector<StablePoseRecord> stable_poses;  // filled by Get
};

class ModelStore {
 public:
  virtual ~ModelStore() = default;

  // Stores a new model and its stable poses. ALREADY_EXISTS when the name is taken, or when a
  // model with the same mesh hash exists (the message names it). Returns the new id.
  virtual absl::StatusOr<int64_t> AddModel(const ModelRecord& model) = 0;

  // Replaces the model called `model.name` (mesh, properties and poses) keeping its id.
  // NOT_FOUND when there is none; ALREADY_EXISTS when another model has the same mesh hash.
  virtual absl::StatusOr<int64_t> ReplaceModel(const ModelRecord& model) = 0;

  // NOT_FOUND for an unknown name. The mesh bytes are read only when `with_mesh`.
  virtual absl::StatusOr<ModelRecord> GetModel(const std::string& name, bool with_mesh) = 0;

  // All models (or those of one category), by name; no mesh bytes, no poses.
  virtual absl::StatusOr<std::vector<ModelRecord>> ListModels(const std::string& category) = 0;

  // NOT_FOUND for an unknown name. Removes the model's poses with it.
  virtual absl::Status DeleteModel(const std::string& name) = 0;

  virtual absl::StatusOr<int64_t> CountModels() = 0;

  // A small key-value table for database-wide facts (e.g. that the demo models were seeded).
  // NOT_FOUND for a key never set.
  virtual absl::StatusOr<std::string> GetSetting(const std::string& key) = 0;
  virtual absl::Status PutSetting(const std::string& key, const std::string& value) = 0;
};

struct SqliteOptions {
  // FULL survives power loss; NORMAL (faster) can lose the last transactions on power loss,
  // never on a killed process (WAL).
  bool synchronous_full = true;
  int busy_timeout_ms = 5000;
  // 0: no limit. A small value makes a deterministic "disk full" for tests.
  int64_t max_page_count = 0;
};

// Opens (creating if needed) a SQLite database and brings its schema up to date. `path` may be
// ":memory:". DATA_LOSS for a file that is not a database or is corrupt; FAILED_PRECONDITION
// for a database written by a newer schema version.
absl::StatusOr<std::unique_ptr<ModelStore>> OpenSqliteModelStore(const std::string& path,
                                                                  const SqliteOptions& options = {});

// The schema version this build writes.
int CurrentSchemaVersion();

}  // namespace afford::storage
