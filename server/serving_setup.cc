#include "server/serving_setup.h"

#include <filesystem>

#include "core/base/status_macros.h"
#include "core/logging/log.h"
#include "service/registration.h"
#include "storage/model_store.h"

namespace afford {

ServingOptions ServingOptionsFor(const ServerConfig& config, bool replica) {
  ServingOptions options;
  options.views.threads = config.view_threads;
  options.descriptors.evidence = config.evidence;
  options.replica = replica;
  return options;
}

absl::StatusOr<std::shared_ptr<ServingModels>> OpenWriterModels(const ServerConfig& config) {
  if (config.db_path != ":memory:") {
    const std::filesystem::path parent = std::filesystem::path(config.db_path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  }
  absl::StatusOr<std::unique_ptr<storage::ModelStore>> store =
      storage::OpenSqliteModelStore(config.db_path);
  if (!store.ok()) {
    return absl::Status(store.status().code(),
                        absl::StrCat("cannot open model database '", config.db_path,
                                     "': ", store.status().message()));
  }
  if (config.demo_models) {
    absl::StatusOr<int> seeded = SeedDemoModels(**store, config.evidence);
    if (!seeded.ok()) {
      return absl::Status(seeded.status().code(),
                          absl::StrCat("seeding demo models failed: ", seeded.status().message()));
    }
    if (*seeded > 0) Log() << "registered " << *seeded << " demo models";
  }
  absl::StatusOr<std::shared_ptr<ServingModels>> models =
      StartServingModels(*std::move(store), ServingOptionsFor(config, /*replica=*/false));
  if (!models.ok()) {
    return absl::Status(models.status().code(),
                        absl::StrCat("cannot load the classifiers or the recognition views: ",
                                     models.status().message()));
  }
  if (auto serving = (*models)->learner->Serving()) {
    Log() << "serving classifier version " << serving->version;
  }
  return models;
}

absl::StatusOr<std::shared_ptr<ServingModels>> OpenReplicaCopy(const std::string& path,
                                                               int64_t version,
                                                               const ServingOptions& options) {
  ASSIGN_OR_RETURN(std::unique_ptr<storage::ModelStore> store, storage::OpenSqliteModelStore(path));
  ASSIGN_OR_RETURN(std::shared_ptr<ServingModels> models,
                   StartServingModels(std::move(store), options));
  models->snapshot_version = version;
  models->remove_file = path;
  return models;
}

LiveCounts SampleLiveCounts(const ServingSource& serving, const FrameAdmission& admission,
                            const SnapshotPublisher* publisher) {
  LiveCounts counts;
  const AdmissionCounts frames = admission.Counts();
  counts.frames_in_flight = frames.in_work;
  counts.frames_queued = frames.queued;
  counts.frames_refused = frames.rejected;
  if (publisher != nullptr) counts.snapshot_version = publisher->LatestVersion();
  const std::shared_ptr<const ServingModels> models = serving.Current();
  if (!models) return counts;
  if (publisher == nullptr) counts.snapshot_version = models->snapshot_version;
  if (absl::StatusOr<int64_t> n = models->store->CountModels(); n.ok()) counts.models = *n;
  if (const auto not_ready = models->catalog->NotReady()) {
    for (const std::string& name : *not_ready) {
      counts.views_pending += models->catalog->StateOf(name) == "pending";
    }
  }
  if (const auto classifiers = models->learner->Serving()) {
    counts.serving_classifier_version = classifiers->version;
  }
  if (absl::StatusOr<std::vector<storage::JobRecord>> jobs = models->store->ListJobs(); jobs.ok()) {
    for (const storage::JobRecord& job : *jobs) {
      counts.jobs_queued += job.state == "queued";
      counts.jobs_running += job.state == "running";
    }
  }
  return counts;
}

}  // namespace afford
