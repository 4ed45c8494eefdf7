#include "service/serving_models.h"

#include <filesystem>

#include "core/base/status_macros.h"
#include "core/logging/log.h"

namespace afford {

ServingModels::~ServingModels() {
  // Users of the store first, the store last, then its file.
  records.reset();
  meshes.reset();
  catalog.reset();
  learner.reset();
  store.reset();
  if (!remove_file.empty()) {
    std::error_code ec;
    for (const char* suffix : {"", "-wal", "-shm"}) {
      std::filesystem::remove(remove_file + suffix, ec);
    }
  }
}

absl::StatusOr<std::shared_ptr<ServingModels>> StartServingModels(
    std::unique_ptr<storage::ModelStore> store, const ServingOptions& options) {
  auto models = std::make_shared<ServingModels>();
  models->store = std::move(store);
  models->learner = std::make_unique<AffordanceLearner>(models->store.get(), options.descriptors);
  RETURN_IF_ERROR(models->learner->Start(options.replica));
  models->catalog = std::make_unique<ViewCatalog>(models->store.get(), options.views,
                                                  /*make_views=*/!options.replica);
  RETURN_IF_ERROR(models->catalog->Start());
  models->meshes = std::make_unique<ModelMeshes>(models->store.get());
  models->records = std::make_unique<ModelRecords>(models->store.get());
  models->loaded_at = UtcIso8601Now();
  return models;
}

std::shared_ptr<const ServingModels> ServingSource::Current() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return current_;
}

void ServingSource::Swap(std::shared_ptr<ServingModels> next) {
  std::shared_ptr<const ServingModels> previous;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    previous = std::move(current_);
    current_ = std::move(next);
  }
  // `previous` is released here, outside the lock; calls still using it keep it alive.
}

}  // namespace afford
