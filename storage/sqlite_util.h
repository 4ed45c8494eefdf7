#pragma once
// RAII wrappers over the sqlite3 C API: a connection, prepared statements, transactions.
// Every failure becomes an absl::Status with a code that says what kind of failure it was.

#include <sqlite3.h>

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"

namespace afford::storage {

// Maps a sqlite3 result code to a status: constraint -> ALREADY_EXISTS, corrupt or not a
// database -> DATA_LOSS, full -> RESOURCE_EXHAUSTED, busy or locked -> UNAVAILABLE.
absl::Status SqliteStatus(int code, sqlite3* db, const std::string& context);

class Statement {
 public:
  Statement() = default;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement(Statement&& other) noexcept : db_(other.db_), stmt_(other.stmt_) {
    other.stmt_ = nullptr;
  }
  ~Statement() { sqlite3_finalize(stmt_); }

  static absl::StatusOr<Statement> Prepare(sqlite3* db, const std::string& sql);

  Statement& Bind(int i, int64_t v) { return Check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& Bind(int i, double v) { return Check(sqlite3_bind_double(stmt_, i, v)); }
  Statement& Bind(int i, const std::string& v) {
    return Check(
        sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  // Not copied (meshes are large): `data` must stay valid until Run()/Step() has finished.
  Statement& BindBlob(int i, const void* data, size_t size) {
    return Check(sqlite3_bind_blob64(stmt_, i, data, size, SQLITE_STATIC));
  }

  // Clears the bindings and rewinds, so that a prepared statement runs again.
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    bind_status_ = absl::OkStatus();
  }

  // Runs a statement that returns no rows.
  absl::Status Run();
  // Steps once: true with a row, false when done.
  absl::StatusOr<bool> Step();

  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  double Double(int col) const { return sqlite3_column_double(stmt_, col); }
  std::string Text(int col) const;
  std::string Blob(int col) const;

 private:
  Statement& Check(int code) {
    if (code != SQLITE_OK && bind_status_.ok()) bind_status_ = SqliteStatus(code, db_, "bind");
    return *this;
  }
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
  absl::Status bind_status_;
};

absl::Status Exec(sqlite3* db, const std::string& sql);

// BEGIN IMMEDIATE on construction; rolls back on destruction unless Commit() succeeded.
class Transaction {
 public:
  static absl::StatusOr<Transaction> Begin(sqlite3* db);
  Transaction(Transaction&& other) noexcept : db_(other.db_) { other.db_ = nullptr; }
  Transaction(const Transaction&) = delete;
  ~Transaction();
  absl::Status Commit();

 private:
  explicit Transaction(sqlite3* db) : db_(db) {}
  sqlite3* db_;
};

}  // namespace afford::storage
