#include "storage/snapshot.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "storage/sqlite_util.h"

namespace afford::storage {

absl::Status SyncPath(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return absl::InternalError(absl::StrCat("cannot open '", path, "' to sync it"));
  const int synced = ::fsync(fd);
  ::close(fd);
  if (synced != 0) return absl::InternalError(absl::StrCat("fsync of '", path, "' failed"));
  return absl::OkStatus();
}

absl::Status WriteDatabaseSnapshot(const std::string& db_path, const std::string& out_path) {
  const std::string tmp = out_path + ".tmp";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  sqlite3* db = nullptr;
  const int opened = sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  if (opened != SQLITE_OK) {
    absl::Status status = SqliteStatus(opened, db, "opening the database to copy it");
    sqlite3_close(db);
    return status;
  }
  sqlite3_busy_timeout(db, 10000);
  sqlite3_stmt* statement = nullptr;
  int code = sqlite3_prepare_v2(db, "VACUUM INTO ?1", -1, &statement, nullptr);
  if (code == SQLITE_OK) {
    sqlite3_bind_text(statement, 1, tmp.c_str(), -1, SQLITE_TRANSIENT);
    code = sqlite3_step(statement);
  }
  absl::Status copied =
      code == SQLITE_DONE ? absl::OkStatus() : SqliteStatus(code, db, "copying the database");
  sqlite3_finalize(statement);
  sqlite3_close(db);
  if (!copied.ok()) {
    std::filesystem::remove(tmp, ec);
    return copied;
  }
  RETURN_IF_ERROR(SyncPath(tmp));
  std::filesystem::rename(tmp, out_path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return absl::InternalError(absl::StrCat("cannot rename the copy to '", out_path, "'"));
  }
  const std::string dir = std::filesystem::path(out_path).parent_path().string();
  return SyncPath(dir.empty() ? "." : dir);
}

}  // namespace afford::storage
