#pragma once
// How affordd assembles what it serves from its configuration: the writer's own database, or
// a replica's copies of the writer's; and the live counts its metrics show.

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/config.h"
#include "server/metrics.h"
#include "service/frame_admission.h"
#include "service/serving_models.h"
#include "service/snapshots.h"

namespace afford {

ServingOptions ServingOptionsFor(const ServerConfig& config, bool replica);

// Opens (or creates) config.db_path, seeds the demo models into a new database if asked, and
// starts the learner and the views.
absl::StatusOr<std::shared_ptr<ServingModels>> OpenWriterModels(const ServerConfig& config);

// Opens a replica's copy of the writer's database; the file is deleted once it is no longer
// served.
absl::StatusOr<std::shared_ptr<ServingModels>> OpenReplicaCopy(const std::string& path,
                                                               int64_t version,
                                                               const ServingOptions& options);

// The gauges of the metrics endpoint, read when it is scraped. `publisher` null on a replica.
LiveCounts SampleLiveCounts(const ServingSource& serving, const FrameAdmission& admission,
                            const SnapshotPublisher* publisher);

}  // namespace afford
