#include "server/replica_follower.h"

#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "affordance/v1/affordance.grpc.pb.h"
#include "core/base/status_macros.h"
#include "core/logging/log.h"
#include "server/access.h"
#include "service/snapshots.h"
#include "storage/snapshot.h"

namespace afford {
namespace {

namespace fs = std::filesystem;
namespace pb = ::affordance::v1;

}  // namespace

ReplicaFollower::ReplicaFollower(FollowerOptions options)
    : options_(std::move(options)),
      source_(options_.writer_address.empty() ? options_.snapshots_dir : options_.writer_address) {
  // Copies a previous run left behind are not trusted: the writer is asked again.
  std::error_code ec;
  const fs::path db(options_.local_db);
  const fs::path dir = db.parent_path().empty() ? fs::path(".") : db.parent_path();
  const std::string prefix = db.filename().string() + ".v";
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 || name == db.filename().string() + ".incoming") {
      fs::remove(entry.path(), ec);
    }
  }
}

ReplicaFollower::~ReplicaFollower() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    if (in_flight_ != nullptr) in_flight_->TryCancel();
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void ReplicaFollower::Start() {
  thread_ = std::thread([this] {
    if (options_.writer_address.empty()) {
      FollowDirectory();
    } else {
      FollowWriter();
    }
  });
}

bool ReplicaFollower::Sleep(std::chrono::milliseconds duration) {
  std::unique_lock<std::mutex> lock(mutex_);
  return !wake_.wait_for(lock, duration, [&] { return stopping_; });
}

void ReplicaFollower::Report(const absl::Status& status) {
  const std::string text = status.ToString();
  if (text == last_error_) return;  // once per distinct trouble, not once per retry
  last_error_ = text;
  if (!status.ok()) {
    Log(LogLevel::kWarning).With("writer", source_)
        << "cannot follow the writer " << source_ << ": " << status.message();
  }
}

absl::Status ReplicaFollower::HandOver(const std::string& incoming, int64_t version) {
  const std::string path = absl::StrCat(options_.local_db, ".v", version);
  std::error_code ec;
  fs::rename(incoming, path, ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot rename ", incoming, ": ", ec.message()));
  if (absl::Status taken = options_.on_snapshot(path, version); !taken.ok()) {
    fs::remove(path, ec);
    return taken;
  }
  version_ = version;
  return absl::OkStatus();
}

absl::Status ReplicaFollower::FetchOnce(grpc::Channel& channel, bool* got_one) {
  *got_one = false;
  auto stub = pb::Replication::NewStub(std::shared_ptr<grpc::Channel>(&channel, [](auto*) {}));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(options_.wait_s + 300));
  if (!options_.token.empty()) context.AddMetadata("authorization", "Bearer " + options_.token);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return absl::CancelledError("stopping");
    in_flight_ = &context;
  }
  pb::GetSnapshotRequest request;
  request.set_after_version(version_);
  request.set_wait_s(options_.wait_s);
  std::unique_ptr<grpc::ClientReader<pb::SnapshotChunk>> reader =
      stub->GetSnapshot(&context, request);
  const std::string incoming = options_.local_db + ".incoming";
  std::ofstream out;
  Sha256Stream sha;
  int64_t version = 0, total = -1, received = 0;
  std::string expected_sha;
  pb::SnapshotChunk chunk;
  while (reader->Read(&chunk)) {
    if (!out.is_open()) {
      version = chunk.version();
      total = chunk.total_bytes();
      out.open(incoming, std::ios::binary | std::ios::trunc);
    }
    out.write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    sha.Update(chunk.data().data(), chunk.data().size());
    received += static_cast<int64_t>(chunk.data().size());
    if (!chunk.sha256().empty()) expected_sha = chunk.sha256();
  }
  const grpc::Status finished = reader->Finish();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    in_flight_ = nullptr;
  }
  std::error_code ec;
  if (!finished.ok()) {
    fs::remove(incoming, ec);
    return absl::Status(static_cast<absl::StatusCode>(finished.error_code()),
                        finished.error_message());
  }
  if (!out.is_open()) return absl::OkStatus();  // nothing newer within wait_s
  out.close();
  if (version <= version_ || received != total || sha.HexDigest() != expected_sha || !out) {
    fs::remove(incoming, ec);
    return absl::DataLossError(absl::StrCat("snapshot ", version, " arrived damaged (", received,
                                            " of ", total, " bytes)"));
  }
  RETURN_IF_ERROR(storage::SyncPath(incoming));
  RETURN_IF_ERROR(HandOver(incoming, version));
  *got_one = true;
  return absl::OkStatus();
}

void ReplicaFollower::FollowWriter() {
  grpc::ChannelArguments arguments;
  arguments.SetMaxReceiveMessageSize(16 << 20);
  auto credentials =
      options_.credentials ? options_.credentials : grpc::InsecureChannelCredentials();
  std::shared_ptr<grpc::Channel> channel =
      grpc::CreateCustomChannel(options_.writer_address, credentials, arguments);
  auto back_off = std::chrono::milliseconds(250);
  while (true) {
    bool got_one = false;
    const absl::Status fetched = FetchOnce(*channel, &got_one);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return;
    }
    Report(fetched);
    if (fetched.ok()) {
      back_off = std::chrono::milliseconds(250);
      continue;  // at once: the next call waits for a change on the writer
    }
    if (!Sleep(back_off)) return;
    back_off = std::min(back_off * 2, std::chrono::milliseconds(5000));
  }
}

void ReplicaFollower::FollowDirectory() {
  while (true) {
    absl::StatusOr<SnapshotInfo> latest = ReadLatestSnapshot(options_.snapshots_dir);
    absl::Status status = latest.status();
    if (latest.ok() && latest->version > version_) {
      const std::string incoming = options_.local_db + ".incoming";
      std::error_code ec;
      fs::copy_file(latest->path, incoming, fs::copy_options::overwrite_existing, ec);
      status = ec ? absl::UnavailableError(
                        absl::StrCat("cannot copy ", latest->path, ": ", ec.message()))
                  : storage::SyncPath(incoming);
      if (status.ok()) status = HandOver(incoming, latest->version);
    }
    Report(status.ok() || absl::IsNotFound(status) ? absl::OkStatus() : status);
    if (!Sleep(std::chrono::milliseconds(500))) return;
  }
}

}  // namespace afford
