// Thin RAII over sqlite3: a connection, prepared statements with bound parameters, and transactions
// that roll back unless committed. SQL text is always a constant; values only ever go through bind().
#pragma once
#include <map>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include <sqlite3.h>

#include "drivers/core/error.h"

namespace flarerig {

using SqlValue = std::variant<std::nullptr_t, std::int64_t, double, std::string>;

class Statement {
 public:
  Statement(sqlite3* db, sqlite3_stmt* stmt, bool owned = true) : db_(db), stmt_(stmt), owned_(owned) {}
  Statement(Statement&& other) noexcept : db_(other.db_), stmt_(other.stmt_), owned_(other.owned_) { other.stmt_ = nullptr; }
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  ~Statement() {
    if (owned_) sqlite3_finalize(stmt_);
    else if (stmt_) { sqlite3_reset(stmt_); sqlite3_clear_bindings(stmt_); }  // back into the cache, idle
  }

  Statement& bind(int index, std::int64_t v);
  Statement& bind(int index, int v) { return bind(index, static_cast<std::int64_t>(v)); }
  Statement& bind(int index, double v);
  Statement& bind(int index, std::string_view v);
  Statement& bind(int index, const char* v) { return bind(index, std::string_view(v)); }
  Statement& bind(int index, std::nullptr_t);
  template <typename T>
  Statement& bind(int index, const std::optional<T>& v) {
    return v ? bind(index, *v) : bind(index, nullptr);
  }

  // Steps once: true when a row is available, false when done.
  Result<bool> step();
  // Runs to completion (for statements without result rows).
  Status run();
  void reset();

  std::int64_t column_int(int col) const { return sqlite3_column_int64(stmt_, col); }
  double column_double(int col) const { return sqlite3_column_double(stmt_, col); }
  std::string column_text(int col) const;
  bool column_is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  int column_type(int col) const { return sqlite3_column_type(stmt_, col); }  // SQLITE_INTEGER, SQLITE_FLOAT, ...
  SqlValue column_value(int col) const;
  int column_count() const { return sqlite3_column_count(stmt_); }
  std::string column_name(int col) const { return sqlite3_column_name(stmt_, col); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  bool owned_ = true;
  Error bind_error_;
  bool bind_failed_ = false;
  void check_bind(int rc);
};

class Database {
 public:
  enum class Mode { ReadWrite, ReadOnly };
  static Result<Database> open(const std::filesystem::path& path, Mode mode = Mode::ReadWrite);
  Database(Database&& other) noexcept : db_(other.db_), cache_(std::move(other.cache_)) { other.db_ = nullptr; other.cache_.clear(); }
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  ~Database();

  Result<Statement> prepare(std::string_view sql);
  // For the hot INSERTs of the catalogue: compiled once per connection, reset after every use.
  // Constant SQL only; one live use of a given statement at a time.
  Result<Statement> prepare_cached(const char* sql);
  Status exec(std::string_view sql);  // constant SQL only (DDL, pragmas)
  Result<std::int64_t> query_int(std::string_view sql);
  std::int64_t last_insert_id() const { return sqlite3_last_insert_rowid(db_); }
  sqlite3* handle() const { return db_; }
  Error last_error(std::string_view context) const;

 private:
  explicit Database(sqlite3* db) : db_(db) {}
  void finalize_cache();
  sqlite3* db_ = nullptr;
  std::map<const char*, sqlite3_stmt*> cache_;  // keyed by the literal's address
};

// BEGIN IMMEDIATE on construction; rolls back in the destructor unless commit() succeeded.
class Transaction {
 public:
  static Result<Transaction> begin(Database& db);
  Transaction(Transaction&& other) noexcept : db_(other.db_), open_(other.open_) { other.open_ = false; }
  Transaction(const Transaction&) = delete;
  ~Transaction();
  Status commit();

 private:
  explicit Transaction(Database& db) : db_(&db), open_(true) {}
  Database* db_;
  bool open_;
};

}  // namespace flarerig
