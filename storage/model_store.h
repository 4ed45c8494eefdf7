#pragma once
// The model database: registered meshes with their mass properties and stable poses, the
// operator's affordance labels, cached pose descriptors, trained classifier versions with
// their predictions, and background jobs.
// Implementations are thread-safe; every mutating call is one transaction (all or nothing).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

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
  // The computed affordance evidence in this pose, packed (core PackPoseEvidence); empty for
  // a model stored before evidence was computed.
  std::vector<double> evidence;
};

// An operator label of one affordance: by rule (`rules` non-empty; survives a mesh
// replacement) or per pose (`per_pose`, dropped when the mesh is replaced).
struct AffordanceLabelRecord {
  std::string affordance;          // "rollable", ... (core/affordances.h names)
  std::vector<std::string> rules;  // "upright", "side", ...
  double tolerance_deg = 25.0;
  std::string up_axis;  // the axis the rules refer to; empty: the model's
  // One character per stable pose: '1' available, '0' not, '?' uncertain, '.' unlabelled.
  std::string per_pose;
};

// What one classifier version predicts for one model: per pose (pose-major), per affordance
// (core order), the probability that it is available; NaN where the version has no
// classifier for that affordance.
struct PredictionRecord {
  int64_t classifier_version = 0;
  std::vector<double> available_probability;
};

// A cached pose descriptor; the key names the mesh, the pose and every descriptor parameter.
struct DescriptorCacheEntry {
  std::string key;
  std::vector<float> values;
};

struct ModelRecord {
  int64_t id = 0;  // assigned by the store
  std::string name;
  std::string category;
  std::string created_at;  // ISO 8601 UTC, assigned by the store
  std::string mesh_format;
  std::string mesh_bytes;  // the original file; empty unless asked for
  int64_t mesh_size = 0;   // bytes of the original file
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
  int stable_pose_count = 0;                   // filled by List and Get
  std::vector<StablePoseRecord> stable_poses;  // filled by Get
  std::vector<AffordanceLabelRecord> labels;   // filled by Get; ignored by Add and Replace
  // Add and Replace store it with the model; Get fills that of the serving version, if any.
  std::optional<PredictionRecord> prediction;
  std::vector<DescriptorCacheEntry> descriptors;  // stored by Add and Replace; never read back
  // Part-affordance label per vertex of the imported mesh, one byte each (core/part_labels
  // values); empty: none. Stored by Add and Replace, filled by Get.
  std::string part_labels;
  int part_labelled_vertices = 0;  // filled by List and Get: part_labels.size()
};

// A model's rendered views for recognition, as core/view_recognition serialises them.
struct ModelViewsRecord {
  int64_t model_id = 0;
  std::string params_key;  // the options they were made with; a different key is stale
  std::string data;
  double seconds = 0;
};

struct ClassifierVersionRecord {
  int64_t version = 0;  // assigned by the store, increasing
  std::string created_at;
  int64_t job_id = 0;
  std::string training_set_sha256;
  std::string params;   // JSON: folds, seed, descriptors, classifiers, pose selection
  std::string metrics;  // JSON: every candidate's cross-validation result
  int model_count = 0;
  int example_count = 0;
  double training_seconds = 0;
  std::string classifiers;  // ClassifierSet::Serialize(); filled by GetClassifierVersion only
  bool serving = false;     // filled by List and Get
};

struct JobRecord {
  int64_t id = 0;
  std::string kind;   // "retrain"
  std::string state;  // "queued", "running", "succeeded", "failed", "cancelled"
  double progress = 0;
  std::string message;
  std::string params;  // JSON
  std::string created_at, started_at, finished_at;
  int64_t classifier_version = 0;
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

  // A number that changes whenever anything was written to the database, through this store
  // or any other connection: what was read stays current while it stays the same.
  virtual absl::StatusOr<int64_t> Revision() = 0;

  // A small key-value table for database-wide facts (e.g. that the demo models were seeded).
  // NOT_FOUND for a key never set.
  virtual absl::StatusOr<std::string> GetSetting(const std::string& key) = 0;
  virtual absl::Status PutSetting(const std::string& key, const std::string& value) = 0;

  // The computed evidence of every stable pose of a model (one packed vector per pose, in pose
  // order), written only while the model still has the mesh `mesh_sha256` (FAILED_PRECONDITION
  // once it was replaced; NOT_FOUND once deleted).
  virtual absl::Status PutPoseEvidence(int64_t model_id, const std::string& mesh_sha256,
                                       const std::vector<std::vector<double>>& evidence) = 0;

  // Labels. Sets `set` (replacing the affordance's previous label) and removes `clear`, all
  // or nothing. NOT_FOUND for an unknown model. Callers validate names and pose counts.
  virtual absl::Status UpdateLabels(const std::string& model_name,
                                    const std::vector<AffordanceLabelRecord>& set,
                                    const std::vector<std::string>& clear) = 0;

  // Descriptor cache. NOT_FOUND for a key never stored.
  virtual absl::StatusOr<std::vector<float>> GetCachedDescriptor(const std::string& key) = 0;
  virtual absl::Status PutCachedDescriptors(int64_t model_id,
                                            const std::vector<DescriptorCacheEntry>& entries) = 0;

  // Recognition views, one set per model (replaced by the next Put; dropped with the model or
  // its mesh). NOT_FOUND when none was stored (or the model is gone, for Put).
  virtual absl::Status PutModelViews(const ModelViewsRecord& views) = 0;
  virtual absl::StatusOr<ModelViewsRecord> GetModelViews(int64_t model_id) = 0;

  // Classifier versions. AddClassifierVersion stores the version and its predictions (by
  // model id) and, with `serve`, makes it the serving version, in one transaction. Returns the
  // new version.
  virtual absl::StatusOr<int64_t> AddClassifierVersion(
      const ClassifierVersionRecord& version,
      const std::vector<std::pair<int64_t, PredictionRecord>>& predictions, bool serve) = 0;
  virtual absl::StatusOr<std::vector<ClassifierVersionRecord>> ListClassifierVersions() = 0;
  // NOT_FOUND for an unknown version.
  virtual absl::StatusOr<ClassifierVersionRecord> GetClassifierVersion(int64_t version) = 0;
  // 0 when nothing was ever trained.
  virtual absl::StatusOr<int64_t> GetServingClassifierVersion() = 0;
  // Stores `predictions` (missing ones, e.g. for models added since the version was trained)
  // and switches serving to `version`, in one transaction. NOT_FOUND for an unknown version.
  virtual absl::Status ServeClassifierVersion(
      int64_t version, const std::vector<std::pair<int64_t, PredictionRecord>>& predictions) = 0;
  // NOT_FOUND when the version predicted nothing for the model.
  virtual absl::StatusOr<PredictionRecord> GetPrediction(int64_t model_id, int64_t version) = 0;

  // Jobs. CreateJob starts one as "queued".
  virtual absl::StatusOr<int64_t> CreateJob(const std::string& kind, const std::string& params) = 0;
  // Writes state, progress, message, started_at, finished_at and classifier_version.
  virtual absl::Status UpdateJob(const JobRecord& job) = 0;
  virtual absl::StatusOr<JobRecord> GetJob(int64_t id) = 0;       // NOT_FOUND
  virtual absl::StatusOr<std::vector<JobRecord>> ListJobs() = 0;  // newest first
  // Marks every queued or running job failed with `message` (a restarted server cannot
  // resume them). Returns how many.
  virtual absl::StatusOr<int> FailUnfinishedJobs(const std::string& message) = 0;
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
