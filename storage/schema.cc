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
      // 2: affordance learning: labels, descriptor cache, classifier versions, predictions,
      // background jobs.
      R"sql(
CREATE TABLE affordance_labels (
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  affordance TEXT NOT NULL,
  rules TEXT NOT NULL DEFAULT '',      -- comma-separated rule names; empty: per pose
  tolerance_deg REAL NOT NULL DEFAULT 25,
  up_axis TEXT NOT NULL DEFAULT '',
  per_pose TEXT NOT NULL DEFAULT '',   -- '1', '0', '?', '.' per stable pose
  updated_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  PRIMARY KEY (model_id, affordance)
);
CREATE TABLE pose_descriptors (
  cache_key TEXT PRIMARY KEY,
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  descriptor BLOB NOT NULL             -- little-endian float32 values
);
CREATE INDEX pose_descriptors_by_model ON pose_descriptors(model_id);
CREATE TABLE classifier_versions (
  version INTEGER PRIMARY KEY AUTOINCREMENT,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  job_id INTEGER NOT NULL DEFAULT 0,
  training_set_sha256 TEXT NOT NULL,
  params TEXT NOT NULL,
  metrics TEXT NOT NULL,
  model_count INTEGER NOT NULL,
  example_count INTEGER NOT NULL,
  training_seconds REAL NOT NULL,
  classifiers BLOB NOT NULL
);
CREATE TABLE predictions (
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  classifier_version INTEGER NOT NULL REFERENCES classifier_versions(version) ON DELETE CASCADE,
  available_probability BLOB NOT NULL, -- little-endian doubles, pose-major, 6 per pose
  PRIMARY KEY (model_id, classifier_version)
);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  kind TEXT NOT NULL,
  state TEXT NOT NULL,
  progress REAL NOT NULL DEFAULT 0,
  message TEXT NOT NULL DEFAULT '',
  params TEXT NOT NULL DEFAULT '',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  started_at TEXT NOT NULL DEFAULT '',
  finished_at TEXT NOT NULL DEFAULT '',
  classifier_version INTEGER NOT NULL DEFAULT 0
);
)sql",
      // 3: rendered and described views of each model, for recognition (core/view_recognition).
      R"sql(
CREATE TABLE model_views (
  model_id INTEGER PRIMARY KEY REFERENCES models(id) ON DELETE CASCADE,
  params_key TEXT NOT NULL,            -- the view options and algorithm version they were made with
  data BLOB NOT NULL,                  -- SerializeModelViews()
  seconds REAL NOT NULL,               -- how long rendering and describing took
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))
);
)sql",
      // 4: part-affordance labels per vertex (paper 001), dropped with the model or its mesh.
      R"sql(
CREATE TABLE model_part_labels (
  model_id INTEGER PRIMARY KEY REFERENCES models(id) ON DELETE CASCADE,
  labels BLOB NOT NULL                 -- one byte per vertex of the imported mesh, 0..9
);
)sql",
      // 5: computed affordance evidence per stable pose (core/affordance/computed_evidence.h);
      // empty for poses stored before it, which the server fills in at start.
      R"sql(
ALTER TABLE stable_poses ADD COLUMN evidence BLOB NOT NULL DEFAULT x'';
)sql",
  };
  return kMigrations;
}

}  // namespace afford::storage
