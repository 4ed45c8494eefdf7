#pragma once
// The replica's side: follows the writer's snapshots, over the Replication RPC
// (--replica-of ADDR) or from a directory the writer publishes to (--snapshots DIR), keeps
// each as a local file next to --db (DB.vVERSION, verified and synced), and hands it over to
// be swapped in. Retries with a back-off while the writer is away; never gives up.

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "absl/status/status.h"

namespace afford {

struct FollowerOptions {
  std::string writer_address;                             // HOST:PORT of the writer, or empty
  std::string snapshots_dir;                              // or the directory it publishes to
  std::string local_db;                                   // copies are local_db.vVERSION
  std::shared_ptr<grpc::ChannelCredentials> credentials;  // to the writer (default: insecure)
  std::string token;                                      // bearer token for the writer
  int wait_s = 20;  // how long one GetSnapshot call waits for a change
  // Called with each new copy, in order of version; an error keeps the previous copy.
  std::function<absl::Status(const std::string& path, int64_t version)> on_snapshot;
};

class ReplicaFollower {
 public:
  explicit ReplicaFollower(FollowerOptions options);
  ~ReplicaFollower();  // stops following (cancels a call in flight)
  ReplicaFollower(const ReplicaFollower&) = delete;
  ReplicaFollower& operator=(const ReplicaFollower&) = delete;

  void Start();
  int64_t version() const { return version_; }  // of the newest copy handed over (0: none)
  const std::string& source() const { return source_; }

 private:
  void FollowWriter();
  void FollowDirectory();
  // One GetSnapshot call; true when a copy was handed over.
  absl::Status FetchOnce(grpc::Channel& channel, bool* got_one);
  absl::Status HandOver(const std::string& incoming, int64_t version);
  bool Sleep(std::chrono::milliseconds duration);  // false when stopping
  void Report(const absl::Status& status);

  FollowerOptions options_;
  std::string source_;
  std::atomic<int64_t> version_{0};
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  grpc::ClientContext* in_flight_ = nullptr;  // to cancel on stop
  std::string last_error_;
  std::thread thread_;
};

}  // namespace afford
