// SQLite implementation of ModelStore. One connection guarded by a mutex: registration is rare
// and recognition reads models into memory once, so a single connection is not a bottleneck.

#include <sqlite3.h>

#include <cstring>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/status_macros.h"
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
  std::memcpy(values.data(), blob.data(), values.size() * sizeof(double));
  return values;
}

constexpr char kModelColumns[] =
    "id, name, category, created_at, mesh_format, length(mesh_bytes), mesh_sha256, scale_to_m, "
    "up_axis, vertex_count, face_count, watertight, volume_m3, hull_volume_m3, surface_area_m2, "
    "com_x, com_y, com_z, com_method, bbox_min_x, bbox_min_y, bbox_min_z, bbox_max_x, "
    "bbox_max_y, bbox_max_z, warnings, "
    "(SELECT count(*) FROM stable_poses p WHERE p.model_id = models.id)";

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
      return absl::FailedPreconditionError(absl::StrCat(
          "database schema version ", version, " is newer than this build's ",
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
    RETURN_IF_ERROR(txn.Commit());
    return id;
  }

  absl::StatusOr<int64_t> ReplaceModel(const ModelRecord& model) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Transaction txn, Transaction::Begin(db_));
    ASSIGN_OR_RETURN(const int64_t id, FindId(model.name));
    RETURN_IF_ERROR(CheckHashFree(model.mesh_sha256, model.name));
    ASSIGN_OR_RETURN(Statement del, Statement::Prepare(db_, "DELETE FROM models WHERE id = ?"));
    RETURN_IF_ERROR(del.Bind(1, id).Run());
    ASSIGN_OR_RETURN(const int64_t same_id, InsertModel(model, id));
    RETURN_IF_ERROR(InsertPoses(same_id, model.stable_poses));
    RETURN_IF_ERROR(txn.Commit());
    return same_id;
  }

  absl::StatusOr<ModelRecord> GetModel(const std::string& name, bool with_mesh) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(
        db_, absl::StrCat("SELECT ", kModelColumns, ", ", with_mesh ? "mesh_bytes" : "NULL",
                          " FROM models WHERE name = ?")));
    s.Bind(1, name);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (!found) return absl::NotFoundError(absl::StrCat("no model named '", name, "'"));
    ModelRecord model = ReadModelRow(s);
    if (with_mesh) model.mesh_bytes = s.Blob(27);

    ASSIGN_OR_RETURN(Statement poses, Statement::Prepare(db_,
        "SELECT pose_index, up_x, up_y, up_z, probability, tipping_angle_rad, "
        "stability_margin_m, com_height_m, support_area_m2, table_from_model, support_polygon "
        "FROM stable_poses WHERE model_id = ? ORDER BY pose_index"));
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
      model.stable_poses.push_back(std::move(p));
    }
    return model;
  }

  absl::StatusOr<std::vector<ModelRecord>> ListModels(const std::string& category) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(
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

  absl::StatusOr<std::string> GetSetting(const std::string& key) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_, "SELECT value FROM settings WHERE key = ?"));
    s.Bind(1, key);
    ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return absl::NotFoundError(absl::StrCat("no setting '", key, "'"));
    return s.Text(0);
  }

  absl::Status PutSetting(const std::string& key, const std::string& value) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(
        db_, "INSERT INTO settings (key, value) VALUES (?, ?) "
             "ON CONFLICT(key) DO UPDATE SET value = excluded.value"));
    return s.Bind(1, key).Bind(2, value).Run();
  }

 private:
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
      return absl::AlreadyExistsError(absl::StrCat(
          "a model named '", name, "' exists; choose another name or replace it"));
    }
    return id.status().code() == absl::StatusCode::kNotFound ? absl::OkStatus() : id.status();
  }

  absl::Status CheckHashFree(const std::string& sha256, const std::string& name) {
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(
        db_, "SELECT name FROM models WHERE mesh_sha256 = ? AND name != ?"));
    s.Bind(1, sha256).Bind(2, name);
    ASSIGN_OR_RETURN(const bool found, s.Step());
    if (found) {
      return absl::AlreadyExistsError(absl::StrCat(
          "the same mesh (sha256 ", sha256.substr(0, 12), "...) is already registered as '",
          s.Text(0), "'"));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<int64_t> InsertModel(const ModelRecord& m, int64_t id) {
    ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_,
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
    ASSIGN_OR_RETURN(Statement row, Statement::Prepare(db_,
        "INSERT INTO stable_poses (model_id, pose_index, up_x, up_y, up_z, probability, "
        "tipping_angle_rad, stability_margin_m, com_height_m, support_area_m2, "
        "table_from_model, support_polygon) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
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
      for (const Eigen::Vector3d& v : p.support_polygon) poly.insert(poly.end(), {v.x(), v.y(), v.z()});
      const std::string polygon = PackDoubles(poly.data(), poly.size());
      row.BindBlob(12, polygon.data(), polygon.size());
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
  const int code = sqlite3_open_v2(path.c_str(), &db,
                                   SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                                   nullptr);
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
  RETURN_IF_ERROR(Exec(db, options.synchronous_full ? "PRAGMA synchronous = FULL"
                                                    : "PRAGMA synchronous = NORMAL"));
  if (options.max_page_count > 0) {
    RETURN_IF_ERROR(Exec(db, absl::StrCat("PRAGMA max_page_count = ", options.max_page_count)));
  }
  RETURN_IF_ERROR(Exec(db, "PRAGMA quick_check"));
  RETURN_IF_ERROR(store->Migrate());
  return std::unique_ptr<ModelStore>(std::move(store));
}

}  // namespace afford::storage
