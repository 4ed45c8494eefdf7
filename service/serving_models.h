#pragma once
// The models one database holds, with everything that serves them: the store, the learner,
// the recognition views and the mesh and record caches. A writer keeps one for its life; a
// read replica opens one for each snapshot of the writer's database and swaps it in, and calls
// in flight finish on the one they began with (ServingSource).

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "absl/status/statusor.h"
#include "core/affordance/pose_descriptors.h"
#include "core/recognition/model_views.h"
#include "service/affordance_learner.h"
#include "service/model_meshes.h"
#include "service/model_records.h"
#include "service/view_catalog.h"
#include "storage/model_store.h"

namespace afford {

struct ServingOptions {
  ViewOptions views;
  PoseDescriptorOptions descriptors;
  // A replica's copy: stored views are loaded but none are made (the writer makes them), and
  // the writer's unfinished jobs are left as they are.
  bool replica = false;
};

struct ServingModels {
  ServingModels() = default;
  ~ServingModels();  // stops and closes everything, then removes `remove_file` if set
  ServingModels(const ServingModels&) = delete;
  ServingModels& operator=(const ServingModels&) = delete;

  std::unique_ptr<storage::ModelStore> store;
  std::unique_ptr<AffordanceLearner> learner;
  std::unique_ptr<ViewCatalog> catalog;
  std::unique_ptr<ModelMeshes> meshes;
  std::unique_ptr<ModelRecords> records;
  int64_t snapshot_version = 0;  // of a replica's copy; 0 on a writer
  std::string loaded_at;         // ISO 8601, UTC
  std::string remove_file;       // a replica's copy, deleted once nothing uses it
};

// Starts the learner and the view catalogue on `store`.
absl::StatusOr<std::shared_ptr<ServingModels>> StartServingModels(
    std::unique_ptr<storage::ModelStore> store, const ServingOptions& options);

// The ServingModels calls use now. Thread-safe.
class ServingSource {
 public:
  explicit ServingSource(std::shared_ptr<ServingModels> initial = nullptr)
      : current_(std::move(initial)) {}

  // Null on a replica before its first snapshot.
  std::shared_ptr<const ServingModels> Current() const;
  // The previous models are closed when the last call using them ends.
  void Swap(std::shared_ptr<ServingModels> next);

 private:
  mutable std::mutex mutex_;
  std::shared_ptr<const ServingModels> current_;
};

}  // namespace afford
