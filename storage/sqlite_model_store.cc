// SQLite implementation of ModelStore. One connection guarded by a mutex: registration is rare
// and recognition reads models into memory once, so a single connection is not a bottleneck.

#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/base/status_macros.h"
#include "storage/model_store.h"
#include "storage/schema.h"
#include "storage/sqlite_util.h"

namespace afford::storage {
namespace {

std::string PackDoubles(const double* values, size_t n) {
  return std::string(reinterpret_cast<const char*>(values), n * sizeof(double));
}

std::vector<double> UnpackDoubles(const std::string& blob) {
  std::vector<double> values(blob.size() / sizeof(double));
  if (!values.empty()) std::memcpy(values.data(), blob.data(), values.size() * sizeof(double));
  return values;
}

std::vector<float> UnpackFloats(const std::string& blob) {
  std::vector<float> values(blob.size() / sizeof(float));
  if (!values.empty()) std::memcpy(values.data(), blob.data(), values.size() * sizeof(float));
  return values;
}

constexpr char kServingVersion[] = "serving_classifier_version";

constexpr char kVersionColumns[] =
    "version, created_at, job_id, training_set_sha256, params, metrics, model_count, "
    "example_count, training_seconds";

ClassifierVersionRecord ReadVersionRow(const Statement& s, int64_t serving) {
  ClassifierVersionRecord v;
  v.version = s.Int(0);
  v.created_at = s.Text(1);
  v.job_id = s.Int(2);
  v.training_set_sha256 = s.Text(3);
  v.params = s.Text(4);
  v.metrics = s.Text(5);
  v.model_count = static_cast<int>(s.Int(6));
  v.example_count = static_cast<int>(s.Int(7));
  v.training_seconds = s.Double(8);
  v.serving = v.version == serving;
  return v;
}

constexpr char kJobColumns[] =
    "id, kind, state, progress, message, params, created_at, started_at, finished_at, "
    "classifier_version";

JobRecord ReadJobRow(const Statement& s) {
  JobRecord j;
  j.id = s.Int(0);
  j.kind = s.Text(1);
  j.state = s.Text(2);
  j.progress = s.Double(3);
  j.message = s.Text(4);
  j.params = s.Text(5);
  j.created_at = s.Text(6);
  j.started_at = s.Text(7);
  j.finished_at = s.Text(8);
  j.classifier_version = s.Int(9);
  return j;
}

constexpr char kModelColumns[] =
    "id, name, category, created_at, mesh_format, length(mesh_bytes), mesh_sha256, scale_to_m, "
    "up_axis, vertex_count, face_count, watertight, volume_m3, hull_volume_m3, surface_area_m2, "
    "com_x, com_y, com_z, com_method, bbox_min_x, bbox_min_y, bbox_min_z, bbox_max_x, "
    "bbox_max_y, bbox_max_z, warnings, "
    "(SELECT count(*) FROM stable_poses p WHERE p.model_id = models.id), "
    "(SELECT length(labels) FROM model_part_labels l WHERE l.model_id = models.id)";

ModelRecord ReadModelRow(const Statement& s) {
  ModelRecord m;
  m.id = s.Int(0);
  m.name = s.Text(1);
  m.category = s.Text(2);
  m.created_at = s.Text(3);
  m.mesh_format = s.Text(4);
  m.mesh_size = s.Int(5);
  m.mesh_sha256 = s.Text(6);
  m.scale_to_m = s.Double(7);
  m.up_axis = s.Text(8);
  m.vertex_count = static_cast<int>(s.Int(9));
  m.face_count = static_cast<int>(s.Int(10));
  m.watertight = s.Int(11) != 0;
  m.volume_m3 = s.Double(12);
  m.hull_volume_m3 = s.Double(13);
  m.surface_area_m2 = s.Double(14);
  m.center_of_mass = Eigen::Vector3d(s.Double(15), s.Double(16), s.Double(17));
  m.center_of_mass_method = s.Text(18);
  m.bbox_min = Eigen::Vector3d(s.Double(19), s.Double(20), s.Double(21));
  m.bbox_max = Eigen::Vector3d(s.Double(22), s.Double(23), s.Double(24));
  const std::string warnings = s.Text(25);
  if (!warnings.empty()) m.warnings = absl::StrSplit(warnings, '\n');
  m.stable_pose_count = static_cast<int>(s.Int(26));
  m.part_labelled_vertices = static_cast<int>(s.Int(27));
  return m;
}

class SqliteModelStore final : public ModelStore {
 public:
  explicit SqliteModelStore(sqlite3* db) : db_(db) {}
  ~SqliteModelStore() override { sqlite3_close_v2(db_); }

  absl::Status Migrate() {
    ASSIGN_OR_RETURN(Statement version_query, Statement::Prepare(db_, "PRAGMA user_version"));
    ASSIGN_OR_RETURN(const bool has_row, version_query.Step());
    const int version = has_row ? static_cast<int>(version_query.Int(0)) : 0;
    const auto& migrations = SchemaMigrations();
    if (version > static_cast<int>(migrations.size())) {
      return absl::FailedPreconditionError(absl::StrCat("database schema version ", version,
                                                        " is newer than this build's ",
                                                        migrations.size(), "; upgrade affordd"));
    }
    for (int v = version; v < static_cast<int>(migrations.size()); ++v) {
      ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
      RETURN_IF_ERROR(Exec(db_, migrations[v]));
      RETURN_IF_ERROR(Exec(db_, absl::StrCat("PRAGMA user_version = ", v + 1)));
      RETURN_IF_ERROR(txn.Commit());
    }
    return absl::OkStatus();
  }

  absl::StatusOr<int64_t> AddModel(const ModelRecord& model) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    RETURN_IF_ERROR(CheckNameFree(model.name));
    RETURN_IF_ERROR(CheckHashFree(model.mesh_sha256, model.name));
    ASSIGN_OR_RETURN(const int64_t id, InsertModel(model, /*id=*/0));
    RETURN_IF_ERROR(InsertPoses(id, model.stable_poses));
    RETURN_IF_ERROR(InsertModelExtras(id, model));
    RETURN_IF_ERROR(txn.Commit());
    return id;
  }

  absl::StatusOr<int64_t> ReplaceModel(const ModelRecord& model) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(const int64_t id, FindId(model.name));
    RETURN_IF_ERROR(CheckHashFree(model.mesh_sha256, model.name));
    // Rule labels hold for any mesh; per-pose labels name poses that are gone.
    ASSIGN_OR_RETURN(std::vector<AffordanceLabelRecord> labels, ReadLabels(id));
    labels.erase(std::remove_if(labels.begin(), labels.end(),
                                [](const AffordanceLabelRecord& l) { return l.rules.empty(); }),
                 labels.end());
    ASSIGN_OR_RETURN(Statement del, Statement::Prepare(db_, "DELETE FROM models WHERE id = ?"));
    RETURN_IF_ERROR(del.Bind(1, id).Run());
    ASSIGN_OR_RETURN(const int64_t same_id, InsertModel(model, id));
    RETURN_IF_ERROR(InsertPoses(same_id, model.stable_poses));
    RETURN_IF_ERROR(InsertLabels(same_id, labels));
    RETURN_IF_ERROR(InsertModelExtras(same_id, model));
    RETURN_IF_ERROR(txn.Commit());
    return same_id;
  }

  absl::StatusOr<ModelRecord> GetModel(const std::string& name, bool with_mesh) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_, absl::StrCat("SELECT ", kModelColumns, ", ",
                                                          with_mesh ? "mesh_bytes" : "NULL",
                                                          " FROM models WHERE name = ?")));
    s.Bind(1, name);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no model named '", name, "'"));
    ModelRecord model = ReadModelRow(s);
    if (with_mesh) model.mesh_bytes = s.Blob(28);

    ASSIGN_OR_RETURN(
        Statement poses,
        Statement::Prepare(
            db_,
            "SELECT pose_index, up_x, up_y, up_z, probability, tipping_angle_rad, "
            "stability_margin_m, com_height_m, support_area_m2, table_from_model, support_polygon, "
            "evidence FROM stable_poses WHERE model_id = ? ORDER BY pose_index"));
    poses.Bind(1, model.id);
    while (true) {
      ASSIGN_OR_RETURN(const bool row, poses.Step());
      if (!row) break;
      StablePoseRecord p;
      p.index = static_cast<int>(poses.Int(0));
      p.up = Eigen::Vector3d(poses.Double(1), poses.Double(2), poses.Double(3));
      p.probability = poses.Double(4);
      p.tipping_angle_rad = poses.Double(5);
      p.stability_margin_m = poses.Double(6);
      p.com_height_m = poses.Double(7);
      p.support_area_m2 = poses.Double(8);
      const std::vector<double> m = UnpackDoubles(poses.Blob(9));
      if (m.size() != 16) {
        return absl::DataLossError(absl::StrCat("model '", name, "' pose ", p.index,
                                                " has a table_from_model of ", m.size(),
                                                " values; expected 16"));
      }
      p.table_from_model = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(m.data());
      const std::vector<double> poly = UnpackDoubles(poses.Blob(10));
      for (size_t i = 0; i + 2 < poly.size(); i += 3) {
        p.support_polygon.emplace_back(poly[i], poly[i + 1], poly[i + 2]);
      }
      p.evidence = UnpackDoubles(poses.Blob(11));
      model.stable_poses.push_back(std::move(p));
    }
    ASSIGN_OR_RETURN(model.labels, ReadLabels(model.id));
    ASSIGN_OR_RETURN(
        Statement parts,
        Statement::Prepare(db_, "SELECT labels FROM model_part_labels WHERE model_id = ?"));
    parts.Bind(1, model.id);
    ASSIGN_OR_RETURN(const bool has_parts, parts.Step());
    if (has_parts) model.part_labels = parts.Blob(0);
    ASSIGN_OR_RETURN(const int64_t serving, ServingLocked());
    if (serving > 0) {
      absl::StatusOr<PredictionRecord> prediction = PredictionLocked(model.id, serving);
      if (prediction.ok()) {
        model.prediction = *std::move(prediction);
      } else if (prediction.status().code() != absl::StatusCode::kNotFound) {
        return prediction.status();
      }
    }
    return model;
  }

  absl::StatusOr<std::vector<ModelRecord>> ListModels(const std::string& category) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_, absl::StrCat("SELECT ", kModelColumns, " FROM models",
                              category.empty() ? "" : " WHERE category = ?", " ORDER BY name")));
    if (!category.empty()) s.Bind(1, category);
    std::vector<ModelRecord> models;
    while (true) {
      ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      models.push_back(ReadModelRow(s));
    }
    return models;
  }

  absl::Status DeleteModel(const std::string& name) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(const int64_t id, FindId(name));
    ASSIGN_OR_RETURN(Statement del, Statement::Prepare(db_, "DELETE FROM models WHERE id = ?"));
    RETURN_IF_ERROR(del.Bind(1, id).Run());
    return txn.Commit();
  }

  absl::StatusOr<int64_t> CountModels() override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_, "SELECT count(*) FROM models"));
    ASSIGN_OR_RETURN(const bool row, s.Step());
    return row ? s.Int(0) : 0;
  }

  absl::StatusOr<int64_t> Revision() override {
    std::lock_guard<std::mutex> lock(mutex_);
    // data_version moves with every commit of another connection, total_changes with every
    // row this one wrote (never 2^40 of them).
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_, "PRAGMA data_version"));
    ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return absl::InternalError("PRAGMA data_version gave no row");
    return (s.Int(0) << 40) + sqlite3_total_changes64(db_);
  }

  absl::StatusOr<std::string> GetSetting(const std::string& key) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_, "SELECT value FROM settings WHERE key = ?"));
    s.Bind(1, key);
    ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return absl::NotFoundError(absl::StrCat("no setting '", key, "'"));
    return s.Text(0);
  }

  absl::Status PutSetting(const std::string& key, const std::string& value) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_,
                                        "INSERT INTO settings (key, value) VALUES (?, ?) "
                                        "ON CONFLICT(key) DO UPDATE SET value = excluded.value"));
    return s.Bind(1, key).Bind(2, value).Run();
  }

  absl::Status PutPoseEvidence(int64_t model_id, const std::string& mesh_sha256,
                               const std::vector<std::vector<double>>& evidence) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(Statement mesh,
                     Statement::Prepare(db_, "SELECT mesh_sha256 FROM models WHERE id = ?"));
    mesh.Bind(1, model_id);
    ASSIGN_OR_RETURN(const bool found, mesh.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no model with id ", model_id));
    if (mesh.Text(0) != mesh_sha256) {
      return absl::FailedPreconditionError(
          absl::StrCat("model ", model_id, " has another mesh now; evidence not stored"));
    }
    ASSIGN_OR_RETURN(Statement row, Statement::Prepare(db_,
                                                       "UPDATE stable_poses SET evidence = ? "
                                                       "WHERE model_id = ? AND pose_index = ?"));
    for (size_t i = 0; i < evidence.size(); ++i) {
      row.Reset();
      const std::string packed = PackDoubles(evidence[i].data(), evidence[i].size());
      row.BindBlob(1, packed.data(), packed.size());
      row.Bind(2, model_id).Bind(3, static_cast<int64_t>(i));
      RETURN_IF_ERROR(row.Run());
    }
    return txn.Commit();
  }

  absl::Status UpdateLabels(const std::string& model_name,
                            const std::vector<AffordanceLabelRecord>& set,
                            const std::vector<std::string>& clear) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(const int64_t id, FindId(model_name));
    ASSIGN_OR_RETURN(
        Statement del,
        Statement::Prepare(db_,
                           "DELETE FROM affordance_labels WHERE model_id = ? AND affordance = ?"));
    for (const std::string& affordance : clear) {
      del.Reset();
      RETURN_IF_ERROR(del.Bind(1, id).Bind(2, affordance).Run());
    }
    RETURN_IF_ERROR(InsertLabels(id, set));
    return txn.Commit();
  }

  absl::StatusOr<std::vector<float>> GetCachedDescriptor(const std::string& key) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_, "SELECT descriptor FROM pose_descriptors WHERE cache_key = ?"));
    s.Bind(1, key);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no cached descriptor ", key));
    return UnpackFloats(s.Blob(0));
  }

  absl::Status PutCachedDescriptors(int64_t model_id,
                                    const std::vector<DescriptorCacheEntry>& entries) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    RETURN_IF_ERROR(InsertDescriptors(model_id, entries));
    return txn.Commit();
  }

  absl::Status PutModelViews(const ModelViewsRecord& views) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(Statement exists,
                     Statement::Prepare(db_, "SELECT 1 FROM models WHERE id = ?"));
    exists.Bind(1, views.model_id);
    ASSIGN_OR_RETURN(const bool found, exists.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no model with id ", views.model_id));
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(
                         db_,
                         "INSERT OR REPLACE INTO model_views (model_id, params_key, data, seconds) "
                         "VALUES (?, ?, ?, ?)"));
    s.Bind(1, views.model_id).Bind(2, views.params_key);
    s.BindBlob(3, views.data.data(), views.data.size()).Bind(4, views.seconds);
    RETURN_IF_ERROR(s.Run());
    return txn.Commit();
  }

  absl::StatusOr<ModelViewsRecord> GetModelViews(int64_t model_id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_,
                           "SELECT params_key, data, seconds FROM model_views WHERE model_id = ?"));
    s.Bind(1, model_id);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no views stored for model ", model_id));
    ModelViewsRecord out;
    out.model_id = model_id;
    out.params_key = s.Text(0);
    out.data = s.Blob(1);
    out.seconds = s.Double(2);
    return out;
  }

  absl::StatusOr<int64_t> AddClassifierVersion(
      const ClassifierVersionRecord& v,
      const std::vector<std::pair<int64_t, PredictionRecord>>& predictions, bool serve) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_,
            "INSERT INTO classifier_versions (job_id, training_set_sha256, params, metrics, "
            "model_count, example_count, training_seconds, classifiers) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?)"));
    s.Bind(1, v.job_id).Bind(2, v.training_set_sha256).Bind(3, v.params).Bind(4, v.metrics);
    s.Bind(5, int64_t{v.model_count}).Bind(6, int64_t{v.example_count});
    s.Bind(7, v.training_seconds).BindBlob(8, v.classifiers.data(), v.classifiers.size());
    RETURN_IF_ERROR(s.Run());
    const int64_t version = sqlite3_last_insert_rowid(db_);
    RETURN_IF_ERROR(InsertPredictions(version, predictions));
    if (serve) RETURN_IF_ERROR(PutSettingLocked(kServingVersion, absl::StrCat(version)));
    RETURN_IF_ERROR(txn.Commit());
    return version;
  }

  absl::StatusOr<std::vector<ClassifierVersionRecord>> ListClassifierVersions() override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(const int64_t serving, ServingLocked());
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_, absl::StrCat("SELECT ", kVersionColumns,
                                                          ", NULL FROM classifier_versions "
                                                          "ORDER BY version")));
    std::vector<ClassifierVersionRecord> out;
    while (true) {
      ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      out.push_back(ReadVersionRow(s, serving));
    }
    return out;
  }

  absl::StatusOr<ClassifierVersionRecord> GetClassifierVersion(int64_t version) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(const int64_t serving, ServingLocked());
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_, absl::StrCat("SELECT ", kVersionColumns,
                              ", classifiers FROM classifier_versions WHERE version = ?")));
    s.Bind(1, version);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no classifier version ", version));
    ClassifierVersionRecord v = ReadVersionRow(s, serving);
    v.classifiers = s.Blob(9);
    return v;
  }

  absl::StatusOr<int64_t> GetServingClassifierVersion() override {
    std::lock_guard<std::mutex> lock(mutex_);
    return ServingLocked();
  }

  absl::Status ServeClassifierVersion(
      int64_t version,
      const std::vector<std::pair<int64_t, PredictionRecord>>& predictions) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(
                                      db_, "SELECT 1 FROM classifier_versions WHERE version = ?"));
    s.Bind(1, version);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no classifier version ", version));
    RETURN_IF_ERROR(InsertPredictions(version, predictions));
    RETURN_IF_ERROR(PutSettingLocked(kServingVersion, absl::StrCat(version)));
    return txn.Commit();
  }

  absl::StatusOr<PredictionRecord> GetPrediction(int64_t model_id, int64_t version) override {
    std::lock_guard<std::mutex> lock(mutex_);
    return PredictionLocked(model_id, version);
  }

  absl::StatusOr<int64_t> CreateJob(const std::string& kind, const std::string& params) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_, "INSERT INTO jobs (kind, state, params) VALUES (?, 'queued', ?)"));
    RETURN_IF_ERROR(s.Bind(1, kind).Bind(2, params).Run());
    return sqlite3_last_insert_rowid(db_);
  }

  absl::Status UpdateJob(const JobRecord& job) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_,
                                        "UPDATE jobs SET state = ?, progress = ?, message = ?, "
                                        "started_at = ?, finished_at = ?, "
                                        "classifier_version = ? WHERE id = ?"));
    s.Bind(1, job.state).Bind(2, job.progress).Bind(3, job.message).Bind(4, job.started_at);
    s.Bind(5, job.finished_at).Bind(6, job.classifier_version).Bind(7, job.id);
    RETURN_IF_ERROR(s.Run());
    if (sqlite3_changes(db_) == 0) return absl::NotFoundError(absl::StrCat("no job ", job.id));
    return absl::OkStatus();
  }

  absl::StatusOr<JobRecord> GetJob(int64_t id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_, absl::StrCat("SELECT ", kJobColumns,
                                                                       " FROM jobs WHERE id = ?")));
    s.Bind(1, id);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no job ", id));
    return ReadJobRow(s);
  }

  absl::StatusOr<std::vector<JobRecord>> ListJobs() override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(
                         db_, absl::StrCat("SELECT ", kJobColumns, " FROM jobs ORDER BY id DESC")));
    std::vector<JobRecord> out;
    while (true) {
      ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      out.push_back(ReadJobRow(s));
    }
    return out;
  }

  absl::StatusOr<int> FailUnfinishedJobs(const std::string& message) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_,
                                        "UPDATE jobs SET state = 'failed', message = ?, "
                                        "finished_at = strftime('%Y-%m-%dT%H:%M:%SZ', 'now') "
                                        "WHERE state IN ('queued', 'running')"));
    RETURN_IF_ERROR(s.Bind(1, message).Run());
    return sqlite3_changes(db_);
  }

 private:
  absl::Status InsertLabels(int64_t model_id, const std::vector<AffordanceLabelRecord>& labels) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_,
            "INSERT INTO affordance_labels (model_id, affordance, rules, tolerance_deg, up_axis, "
            "per_pose) VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT(model_id, affordance) DO UPDATE SET "
            "rules = excluded.rules, tolerance_deg = excluded.tolerance_deg, "
            "up_axis = excluded.up_axis, per_pose = excluded.per_pose, "
            "updated_at = strftime('%Y-%m-%dT%H:%M:%SZ', 'now')"));
    for (const AffordanceLabelRecord& l : labels) {
      s.Reset();
      s.Bind(1, model_id).Bind(2, l.affordance).Bind(3, absl::StrJoin(l.rules, ","));
      s.Bind(4, l.tolerance_deg).Bind(5, l.up_axis).Bind(6, l.per_pose);
      RETURN_IF_ERROR(s.Run());
    }
    return absl::OkStatus();
  }

  absl::StatusOr<std::vector<AffordanceLabelRecord>> ReadLabels(int64_t model_id) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_,
            "SELECT affordance, rules, tolerance_deg, up_axis, per_pose FROM affordance_labels "
            "WHERE model_id = ? ORDER BY affordance"));
    s.Bind(1, model_id);
    std::vector<AffordanceLabelRecord> out;
    while (true) {
      ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      AffordanceLabelRecord l;
      l.affordance = s.Text(0);
      const std::string rules = s.Text(1);
      if (!rules.empty()) l.rules = absl::StrSplit(rules, ',');
      l.tolerance_deg = s.Double(2);
      l.up_axis = s.Text(3);
      l.per_pose = s.Text(4);
      out.push_back(std::move(l));
    }
    return out;
  }

  absl::Status InsertDescriptors(int64_t model_id,
                                 const std::vector<DescriptorCacheEntry>& entries) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_,
            "INSERT INTO pose_descriptors (cache_key, model_id, descriptor) VALUES (?, ?, ?) "
            "ON CONFLICT(cache_key) DO UPDATE SET model_id = excluded.model_id, "
            "descriptor = excluded.descriptor"));
    for (const DescriptorCacheEntry& e : entries) {
      s.Reset();
      s.Bind(1, e.key).Bind(2, model_id);
      s.BindBlob(3, e.values.data(), e.values.size() * sizeof(float));
      RETURN_IF_ERROR(s.Run());
    }
    return absl::OkStatus();
  }

  absl::Status InsertPredictions(
      int64_t version, const std::vector<std::pair<int64_t, PredictionRecord>>& predictions) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_,
            "INSERT INTO predictions (model_id, classifier_version, available_probability) "
            "VALUES (?, ?, ?) ON CONFLICT(model_id, classifier_version) DO UPDATE SET "
            "available_probability = excluded.available_probability"));
    for (const auto& [model_id, p] : predictions) {
      s.Reset();
      const std::string blob =
          PackDoubles(p.available_probability.data(), p.available_probability.size());
      s.Bind(1, model_id).Bind(2, version).BindBlob(3, blob.data(), blob.size());
      RETURN_IF_ERROR(s.Run());
    }
    return absl::OkStatus();
  }

  absl::StatusOr<PredictionRecord> PredictionLocked(int64_t model_id, int64_t version) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_,
                           "SELECT available_probability FROM predictions WHERE model_id = ? AND "
                           "classifier_version = ?"));
    s.Bind(1, model_id).Bind(2, version);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) {
      return absl::NotFoundError(
          absl::StrCat("classifier version ", version, " has no prediction for model ", model_id));
    }
    return PredictionRecord{version, UnpackDoubles(s.Blob(0))};
  }

  absl::StatusOr<int64_t> ServingLocked() {
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_, "SELECT value FROM settings WHERE key = ?"));
    s.Bind(1, std::string(kServingVersion));
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return int64_t{0};
    return static_cast<int64_t>(std::stoll(s.Text(0)));
  }

  absl::Status PutSettingLocked(const std::string& key, const std::string& value) {
    ASSIGN_OR_RETURN(Statement s,
                     Statement::Prepare(db_,
                                        "INSERT INTO settings (key, value) VALUES (?, ?) "
                                        "ON CONFLICT(key) DO UPDATE SET value = excluded.value"));
    return s.Bind(1, key).Bind(2, value).Run();
  }

  // Stores what comes with a model record besides the model row and poses.
  absl::Status InsertModelExtras(int64_t id, const ModelRecord& model) {
    RETURN_IF_ERROR(InsertDescriptors(id, model.descriptors));
    if (!model.part_labels.empty()) {
      ASSIGN_OR_RETURN(Statement parts,
                       Statement::Prepare(
                           db_, "INSERT INTO model_part_labels (model_id, labels) VALUES (?, ?)"));
      parts.Bind(1, id);
      parts.BindBlob(2, model.part_labels.data(), model.part_labels.size());
      RETURN_IF_ERROR(parts.Run());
    }
    if (model.prediction.has_value()) {
      RETURN_IF_ERROR(
          InsertPredictions(model.prediction->classifier_version, {{id, *model.prediction}}));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<int64_t> FindId(const std::string& name) {
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_, "SELECT id FROM models WHERE name = ?"));
    s.Bind(1, name);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no model named '", name, "'"));
    return s.Int(0);
  }

  absl::Status CheckNameFree(const std::string& name) {
    absl::StatusOr<int64_t> id = FindId(name);
    if (id.ok()) {
      return absl::AlreadyExistsError(
          absl::StrCat("a model named '", name, "' exists; choose another name or replace it"));
    }
    return id.status().code() == absl::StatusCode::kNotFound ? absl::OkStatus() : id.status();
  }

  absl::Status CheckHashFree(const std::string& sha256, const std::string& name) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_, "SELECT name FROM models WHERE mesh_sha256 = ? AND name != ?"));
    s.Bind(1, sha256).Bind(2, name);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (found) {
      return absl::AlreadyExistsError(absl::StrCat("the same mesh (sha256 ", sha256.substr(0, 12),
                                                   "...) is already registered as '", s.Text(0),
                                                   "'"));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<int64_t> InsertModel(const ModelRecord& m, int64_t id) {
    ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db_,
            "INSERT INTO models (id, name, category, mesh_format, mesh_bytes, mesh_sha256, "
            "scale_to_m, up_axis, vertex_count, face_count, watertight, volume_m3, hull_volume_m3, "
            "surface_area_m2, com_x, com_y, com_z, com_method, bbox_min_x, bbox_min_y, bbox_min_z, "
            "bbox_max_x, bbox_max_y, bbox_max_z, warnings) VALUES "
            "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
    if (id > 0) {
      s.Bind(1, id);
    }  // else NULL: SQLite assigns one
    s.Bind(2, m.name).Bind(3, m.category).Bind(4, m.mesh_format);
    s.BindBlob(5, m.mesh_bytes.data(), m.mesh_bytes.size());
    s.Bind(6, m.mesh_sha256).Bind(7, m.scale_to_m).Bind(8, m.up_axis);
    s.Bind(9, int64_t{m.vertex_count}).Bind(10, int64_t{m.face_count});
    s.Bind(11, int64_t{m.watertight ? 1 : 0}).Bind(12, m.volume_m3).Bind(13, m.hull_volume_m3);
    s.Bind(14, m.surface_area_m2);
    for (int c = 0; c < 3; ++c) s.Bind(15 + c, m.center_of_mass[c]);
    s.Bind(18, m.center_of_mass_method);
    for (int c = 0; c < 3; ++c) s.Bind(19 + c, m.bbox_min[c]).Bind(22 + c, m.bbox_max[c]);
    s.Bind(25, absl::StrJoin(m.warnings, "\n"));
    RETURN_IF_ERROR(s.Run());
    return sqlite3_last_insert_rowid(db_);
  }

  absl::Status InsertPoses(int64_t model_id, const std::vector<StablePoseRecord>& poses) {
    ASSIGN_OR_RETURN(
        Statement row,
        Statement::Prepare(
            db_,
            "INSERT INTO stable_poses (model_id, pose_index, up_x, up_y, up_z, probability, "
            "tipping_angle_rad, stability_margin_m, com_height_m, support_area_m2, "
            "table_from_model, support_polygon, evidence) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
    for (const StablePoseRecord& p : poses) {
      row.Reset();
      row.Bind(1, model_id).Bind(2, int64_t{p.index});
      for (int c = 0; c < 3; ++c) row.Bind(3 + c, p.up[c]);
      row.Bind(6, p.probability).Bind(7, p.tipping_angle_rad).Bind(8, p.stability_margin_m);
      row.Bind(9, p.com_height_m).Bind(10, p.support_area_m2);
      const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> m = p.table_from_model;
      const std::string matrix = PackDoubles(m.data(), 16);
      row.BindBlob(11, matrix.data(), matrix.size());
      std::vector<double> poly;
      for (const Eigen::Vector3d& v : p.support_polygon)
        poly.insert(poly.end(), {v.x(), v.y(), v.z()});
      const std::string polygon = PackDoubles(poly.data(), poly.size());
      row.BindBlob(12, polygon.data(), polygon.size());
      const std::string evidence = PackDoubles(p.evidence.data(), p.evidence.size());
      row.BindBlob(13, evidence.data(), evidence.size());
      RETURN_IF_ERROR(row.Run());
    }
    return absl::OkStatus();
  }

  sqlite3* db_;
  std::mutex mutex_;
};

}  // namespace

int CurrentSchemaVersion() { return static_cast<int>(SchemaMigrations().size()); }

absl::StatusOr<std::unique_ptr<ModelStore>> OpenSqliteModelStore(const std::string& path,
                                                                 const SqliteOptions& options) {
  sqlite3* db = nullptr;
  const int code = sqlite3_open_v2(
      path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (code != SQLITE_OK) {
    absl::Status s = SqliteStatus(code, db, absl::StrCat("open '", path, "'"));
    sqlite3_close_v2(db);
    return s;
  }
  auto store = std::make_unique<SqliteModelStore>(db);
  sqlite3_busy_timeout(db, options.busy_timeout_ms);
  // The first real read: a file that is not a database fails here with DATA_LOSS.
  RETURN_IF_ERROR(Exec(db, "PRAGMA journal_mode = WAL"));
  RETURN_IF_ERROR(Exec(db, "PRAGMA foreign_keys = ON"));
  RETURN_IF_ERROR(Exec(
      db, options.synchronous_full ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL"));
  if (options.max_page_count > 0) {
    RETURN_IF_ERROR(Exec(db, absl::StrCat("PRAGMA max_page_count = ", options.max_page_count)));
  }
  RETURN_IF_ERROR(Exec(db, "PRAGMA quick_check"));
  RETURN_IF_ERROR(store->Migrate());
  return std::unique_ptr<ModelStore>(std::move(store));
}

}  // namespace afford::storage
