#pragma once
// The writer's side of read replicas: consistent snapshots of its database
// (storage::WriteDatabaseSnapshot) made when the database has changed, as files
// DIR/affordd-VERSION.db with DIR/LATEST naming the newest ("VERSION FILE"). Versions grow
// with every snapshot, across restarts too (they are milliseconds since 1970, or one more than
// the last). Replicas take them over an RPC or from the directory.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "storage/model_store.h"

namespace afford {

struct SnapshotInfo {
  int64_t version = 0;  // 0: none made yet
  std::string path;
  int64_t bytes = 0;
};

struct SnapshotOptions {
  std::string dir;  // where the files go (made if missing)
  int keep = 3;     // newest snapshots kept; older ones are deleted
  // At most one snapshot per this interval: a training job writes its progress often.
  std::chrono::milliseconds min_interval{1000};
};

class SnapshotPublisher {
 public:
  SnapshotPublisher(storage::ModelStore* store, std::string db_path, SnapshotOptions options);
  ~SnapshotPublisher();  // stops publishing
  SnapshotPublisher(const SnapshotPublisher&) = delete;
  SnapshotPublisher& operator=(const SnapshotPublisher&) = delete;

  // The newest snapshot, made first when the database changed since the last one.
  absl::StatusOr<SnapshotInfo> Latest();

  // The first snapshot newer than `after_version`, waiting for the database to change until
  // `deadline` or `cancelled()`; then the newest there is (perhaps not newer).
  absl::StatusOr<SnapshotInfo> WaitNewer(int64_t after_version,
                                         std::chrono::steady_clock::time_point deadline,
                                         const std::function<bool()>& cancelled);

  // Publishes in the background: a snapshot within about a second of each change, so that
  // replicas reading the directory see it.
  void StartPublishing();

  // The newest snapshot's version without making one (0: none yet).
  int64_t LatestVersion() const;

 private:
  absl::StatusOr<SnapshotInfo> MakeIfChanged();  // with make_mutex_ held
  void Prune();

  storage::ModelStore* store_;
  const std::string db_path_;
  const SnapshotOptions options_;
  std::mutex make_mutex_;  // one snapshot at a time
  mutable std::mutex mutex_;
  std::condition_variable stop_;
  SnapshotInfo latest_;
  int64_t version_floor_ = 0;  // the directory's newest version when we started
  int64_t latest_revision_ = -1;
  std::chrono::steady_clock::time_point latest_made_{};
  bool stopping_ = false;
  std::thread publisher_;
};

// Reads DIR/LATEST. NOT_FOUND when there is none yet.
absl::StatusOr<SnapshotInfo> ReadLatestSnapshot(const std::string& dir);

}  // namespace afford
