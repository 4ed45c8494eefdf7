#pragma once
// Every model's recognition views (core/view_recognition), kept in memory for Recognize and
// in the database across restarts. Rendering and describing 162 views takes seconds per model,
// so it runs on a background worker after registration; a model is recognisable once its
// views are ready. Thread-safe.

#include <Eigen/Core>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "core/geometry/mesh.h"
#include "core/geometry/part_labels.h"
#include "core/recognition/frame_recognition.h"
#include "core/recognition/model_measures.h"
#include "storage/model_store.h"

namespace afford {

struct CatalogEntry {
  int64_t model_id = 0;
  std::string name;
  std::shared_ptr<const ModelViews> views;
  std::shared_ptr<const TriangleMesh> mesh;  // model frame, metres (for pictures)
  // The colour of each vertex of `mesh` (SurfaceColours); none when its file carries none.
  std::shared_ptr<const std::vector<Rgb>> vertex_colours;
  std::vector<Eigen::Vector3d> stable_ups;   // model frame, by pose index
  std::vector<double> stable_probabilities;  // by pose index
  std::shared_ptr<const std::vector<StablePoseGroup>> stable_pose_groups;  // of the two above
  std::shared_ptr<const ModelMeasures> measures;  // of the views and poses (MeasureModel)
};

class ViewCatalog {
 public:
  // `options.threads` 0 turns views off: nothing is rendered, every model reports "off".
  // Without `make_views` (a replica's copy of the writer's database) stored views are loaded
  // and nothing is rendered: a model without current views stays "pending" until a later copy
  // has them.
  ViewCatalog(storage::ModelStore* store, ViewOptions options, bool make_views = true);
  ~ViewCatalog();
  ViewCatalog(const ViewCatalog&) = delete;
  ViewCatalog& operator=(const ViewCatalog&) = delete;

  // Loads the stored views that are current and queues every other model; starts the worker.
  absl::Status Start();

  // After a model was added or replaced (views made again) or deleted (forgotten).
  void ModelChanged(const std::string& name);

  // Ready models, by name. Shared snapshots: a model replaced meanwhile stays valid here.
  std::vector<std::shared_ptr<const CatalogEntry>> Ready() const;

  // Models queued, being made or failed, by name; with views off (`threads` 0), nullopt: the
  // catalogue then knows no models.
  std::optional<std::vector<std::string>> NotReady() const;

  // "ready", "pending", "failed: <why>" or "off"; "pending" also for a name never seen.
  std::string StateOf(const std::string& name) const;
  // The vertices with colours (CatalogEntry::vertex_colours) of a ready model; 0 otherwise.
  int ColouredVertices(const std::string& name) const;

  // The model whose views are being made now, if any.
  std::optional<std::string> BeingMade() const;

  // How many renderings stopped because their model was deleted or replaced meanwhile (the
  // views of the old mesh would be thrown away).
  int Abandoned() const;

  // Blocks until nothing is queued or being made, or `timeout` passes; true when idle.
  bool WaitIdle(std::chrono::milliseconds timeout) const;

 private:
  void Work();
  absl::Status MakeViews(const std::string& name);

  storage::ModelStore* store_;
  const ViewOptions options_;
  const std::string options_key_;
  const bool make_views_;

  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::map<std::string, std::shared_ptr<const CatalogEntry>> ready_;
  std::map<std::string, std::string> failed_;
  std::deque<std::string> queue_;
  std::string working_on_;
  int abandoned_ = 0;
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace afford
