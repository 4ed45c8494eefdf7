#include "service/snapshots.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/logging/log.h"
#include "storage/snapshot.h"

namespace afford {
namespace {

namespace fs = std::filesystem;

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

absl::Status WriteLatest(const std::string& dir, const SnapshotInfo& info) {
  const std::string tmp = dir + "/LATEST.tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << info.version << " " << fs::path(info.path).filename().string() << "\n";
    if (!out.flush()) return absl::InternalError(absl::StrCat("cannot write ", tmp));
  }
  RETURN_IF_ERROR(storage::SyncPath(tmp));
  std::error_code ec;
  fs::rename(tmp, dir + "/LATEST", ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot rename ", tmp, ": ", ec.message()));
  return storage::SyncPath(dir);
}

}  // namespace

absl::StatusOr<SnapshotInfo> ReadLatestSnapshot(const std::string& dir) {
  std::ifstream in(dir + "/LATEST");
  if (!in) return absl::NotFoundError(absl::StrCat("no snapshot in ", dir, " yet"));
  SnapshotInfo info;
  std::string file;
  if (!(in >> info.version >> file) || info.version <= 0 || file.find('/') != std::string::npos) {
    return absl::DataLossError(absl::StrCat(dir, "/LATEST is not 'VERSION FILE'"));
  }
  info.path = dir + "/" + file;
  std::error_code ec;
  info.bytes = static_cast<int64_t>(fs::file_size(info.path, ec));
  if (ec) return absl::NotFoundError(absl::StrCat(info.path, " is gone"));
  return info;
}

SnapshotPublisher::SnapshotPublisher(storage::ModelStore* store, std::string db_path,
                                     SnapshotOptions options)
    : store_(store), db_path_(std::move(db_path)), options_(std::move(options)) {
  std::error_code ec;
  fs::create_directories(options_.dir, ec);
  // Versions go on from the directory's newest, should the clock have gone back.
  if (absl::StatusOr<SnapshotInfo> previous = ReadLatestSnapshot(options_.dir); previous.ok()) {
    version_floor_ = previous->version;
  }
}

SnapshotPublisher::~SnapshotPublisher() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  stop_.notify_all();
  if (publisher_.joinable()) publisher_.join();
}

int64_t SnapshotPublisher::LatestVersion() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_.version;
}

absl::StatusOr<SnapshotInfo> SnapshotPublisher::MakeIfChanged() {
  ASSIGN_OR_RETURN(const int64_t revision, store_->Revision());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool recent = std::chrono::steady_clock::now() - latest_made_ < options_.min_interval;
    if (latest_.version > 0 && (revision == latest_revision_ || recent)) return latest_;
  }
  SnapshotInfo made;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    made.version = std::max(NowMs(), std::max(latest_.version, version_floor_) + 1);
  }
  made.path = absl::StrCat(options_.dir, "/affordd-", made.version, ".db");
  RETURN_IF_ERROR(storage::WriteDatabaseSnapshot(db_path_, made.path));
  std::error_code ec;
  made.bytes = static_cast<int64_t>(fs::file_size(made.path, ec));
  RETURN_IF_ERROR(WriteLatest(options_.dir, made));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    latest_ = made;
    latest_revision_ = revision;
    latest_made_ = std::chrono::steady_clock::now();
  }
  Log().With("snapshot_version", made.version).With("bytes", made.bytes)
      << "database snapshot " << made.version << " (" << made.bytes / 1024 << " KiB)";
  Prune();
  return made;
}

void SnapshotPublisher::Prune() {
  std::vector<std::pair<int64_t, fs::path>> snapshots;
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator(options_.dir, ec)) {
    const std::string name = entry.path().filename().string();
    int64_t version = 0;
    if (name.rfind("affordd-", 0) == 0 && name.size() > 11 &&
        name.compare(name.size() - 3, 3, ".db") == 0 &&
        (std::istringstream(name.substr(8, name.size() - 11)) >> version)) {
      snapshots.emplace_back(version, entry.path());
    }
  }
  std::sort(snapshots.rbegin(), snapshots.rend());
  for (size_t i = static_cast<size_t>(std::max(options_.keep, 1)); i < snapshots.size(); ++i) {
    fs::remove(snapshots[i].second, ec);
  }
}

absl::StatusOr<SnapshotInfo> SnapshotPublisher::Latest() {
  std::lock_guard<std::mutex> make(make_mutex_);
  return MakeIfChanged();
}

absl::StatusOr<SnapshotInfo> SnapshotPublisher::WaitNewer(
    int64_t after_version, std::chrono::steady_clock::time_point deadline,
    const std::function<bool()>& cancelled) {
  while (true) {
    absl::StatusOr<SnapshotInfo> latest = Latest();
    if (!latest.ok() || latest->version > after_version) return latest;
    if (std::chrono::steady_clock::now() >= deadline || (cancelled && cancelled())) return latest;
    std::unique_lock<std::mutex> lock(mutex_);
    stop_.wait_for(lock, std::chrono::milliseconds(250), [&] { return stopping_; });
    if (stopping_) return latest;
  }
}

void SnapshotPublisher::StartPublishing() {
  publisher_ = std::thread([this] {
    while (true) {
      if (absl::StatusOr<SnapshotInfo> made = Latest(); !made.ok()) {
        Log(LogLevel::kError) << "database snapshot failed: " << made.status();
      }
      std::unique_lock<std::mutex> lock(mutex_);
      if (stop_.wait_for(lock, std::chrono::milliseconds(500), [&] { return stopping_; })) return;
    }
  });
}

}  // namespace afford
