#pragma once
/// \file sqlite_util.h
/// Thin RAII helpers over the SQLite3 C API for the curriculum's database (private to curriculum).
/// A Statement owns one sqlite3_stmt (finalized on destruction); a Transaction rolls back unless
/// committed, so an early return on an error writes nothing partial.

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "pliant/core/status.h"

namespace pliant::curriculum::internal {

/// "context: sqlite message (code N)" for the last error on `db`.
inline core::Status SqliteError(sqlite3* db, const std::string& context) {
  const int code = db != nullptr ? sqlite3_extended_errcode(db) : SQLITE_ERROR;
  const char* message = db != nullptr ? sqlite3_errmsg(db) : "no connection";
  return core::Status::Error(context + ": " + message + " (SQLite code " + std::to_string(code) + ")");
}

/// One prepared statement. Bind indices start at 1 (SQLite's convention), columns at 0.
class Statement {
 public:
  Statement() = default;
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement(Statement&& other) noexcept : db_(other.db_), stmt_(std::exchange(other.stmt_, nullptr)) {}
  Statement& operator=(Statement&& other) noexcept {
    if (this != &other) {
      sqlite3_finalize(stmt_);
      db_ = other.db_;
      stmt_ = std::exchange(other.stmt_, nullptr);
    }
    return *this;
  }

  /// Compiles `sql` on `db`.
  core::Status Prepare(sqlite3* db, const std::string& sql) {
    sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    db_ = db;
    if (sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &stmt_, nullptr) != SQLITE_OK)
      return SqliteError(db, "preparing \"" + sql + "\"");
    return core::Status::Ok();
  }
  bool prepared() const { return stmt_ != nullptr; }

  /// Clears the bindings and rewinds the statement for another run.
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }

  void Bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void Bind(int i, int v) { sqlite3_bind_int64(stmt_, i, v); }
  void Bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); }
  void Bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  /// Binds text that outlives the statement's next Step (no copy).
  void BindStatic(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC);
  }
  /// Binds a blob that outlives the statement's next Step (no copy).
  void BindBlob(int i, const std::vector<std::uint8_t>& v) {
    sqlite3_bind_blob64(stmt_, i, v.data(), v.size(), SQLITE_STATIC);
  }
  void BindNull(int i) { sqlite3_bind_null(stmt_, i); }

  /// One step: SQLITE_ROW, SQLITE_DONE or an error code (sqlite3_errmsg has the message).
  int Step() { return sqlite3_step(stmt_); }
  /// Runs a statement that returns no rows to completion.
  core::Status Run(const std::string& context) {
    const int rc = Step();
    if (rc != SQLITE_DONE && rc != SQLITE_ROW) return SqliteError(db_, context);
    return core::Status::Ok();
  }

  std::int64_t Int64(int col) const { return sqlite3_column_int64(stmt_, col); }
  double Double(int col) const { return sqlite3_column_double(stmt_, col); }
  bool IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::string Text(int col) const {
    const unsigned char* p = sqlite3_column_text(stmt_, col);
    const int n = sqlite3_column_bytes(stmt_, col);
    return p != nullptr ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n))
                        : std::string();
  }
  const std::uint8_t* Blob(int col, std::size_t* size) const {
    const void* p = sqlite3_column_blob(stmt_, col);
    *size = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col));
    return static_cast<const std::uint8_t*>(p);
  }

 private:
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
};

/// Runs SQL without results (several statements allowed).
inline core::Status Exec(sqlite3* db, const std::string& sql, const std::string& context) {
  char* message = nullptr;
  if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string text = message != nullptr ? message : sqlite3_errmsg(db);
    sqlite3_free(message);
    return core::Status::Error(context + ": " + text);
  }
  return core::Status::Ok();
}

/// A write transaction (BEGIN IMMEDIATE: takes the write lock at once, so the busy timeout applies
/// at the start and never as a deadlock in the middle). Rolls back in the destructor unless
/// Commit() succeeded.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) {}
  ~Transaction() {
    if (open_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  core::Status Begin(const std::string& context) {
    if (sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK)
      return SqliteError(db_, context + ": starting a transaction");
    open_ = true;
    return core::Status::Ok();
  }
  core::Status Commit(const std::string& context) {
    if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK)
      return SqliteError(db_, context + ": committing");  // the destructor rolls back
    open_ = false;
    return core::Status::Ok();
  }

 private:
  sqlite3* db_;
  bool open_ = false;
};

}  // namespace pliant::curriculum::internal
