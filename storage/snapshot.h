#pragma once
// Consistent copies of a model database, for read replicas: SQLite's VACUUM INTO on a
// connection of its own (one read transaction, so the copy is one committed state even while
// the writer goes on), then fsync and an atomic rename, so that a reader sees a whole file or
// none.

#include <string>

#include "absl/status/status.h"

namespace afford::storage {

// Copies the database at `db_path` to `out_path` (replaced if it exists). The copy is written
// to `out_path`.tmp, synced to disk, renamed, and its directory synced.
absl::Status WriteDatabaseSnapshot(const std::string& db_path, const std::string& out_path);

// fsync of a file or a directory.
absl::Status SyncPath(const std::string& path);

}  // namespace afford::storage
