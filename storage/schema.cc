#include "storage/schema.h"

namespace afford::storage {

const std::vector<std::string>& SchemaMigrations() {
  static const std::vector<std::string> kMigrations = {
      // 1: models and their stable poses.
      R"sql(
CREATE TABLE models (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL UNIQUE,
  category TEXT NOT NULL DEFAULT '',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  mesh_format TEXT NOT NULL,
  mesh_bytes BLOB NOT NULL,
  mesh_sha256 TEXT NOT NULL UNIQUE,
  scale_to_m REAL NOT NULL,
  up_axis TEXT NOT NULL,
  vertex_count INTEGER NOT NULL,
  face_count INTEGER NOT NULL,
  watertight INTEGER NOT NULL,
  volume_m3 REAL NOT NULL,
  hull_volume_m3 REAL NOT NULL,
  surface_area_m2 REAL NOT NULL,
  com_x REAL NOT NULL, com_y REAL NOT NULL, com_z REAL NOT NULL,
  com_method TEXT NOT NULL,
  bbox_min_x REAL NOT NULL, bbox_min_y REAL NOT NULL, bbox_min_z REAL NOT NULL,
  bbox_max_x REAL NOT NULL, bbox_max_y REAL NOT NULL, bbox_max_z REAL NOT NULL,
  warnings TEXT NOT NULL DEFAULT ''
);
CREATE TABLE stable_poses (
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  pose_index INTEGER NOT NULL,
  up_x REAL NOT NULL, up_y REAL NOT NULL, up_z REAL NOT NULL,
  probability REAL NOT NULL,
  tipping_angle_rad REAL NOT NULL,
  stability_margin_m REAL NOT NULL,
  com_height_m REAL NOT NULL,
  support_area_m2 REAL NOT NULL,
  table_from_model BLOB NOT NULL,   -- 16 little-endian doubles, row-major
  support_polygon BLOB NOT NULL,    -- 3 doubles per vertex, model frame
  PRIMARY KEY (model_id, pose_index)
);
CREATE INDEX models_by_category ON models(category);
CREATE TABLE settings (
  key TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
)sql",
  };
  return kMigrations;
}

}  // namespace afford::storage
