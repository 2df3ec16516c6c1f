// Thin RAII over the catalogue's database: a connection, prepared statements with bound parameters, and
// transactions that roll back unless committed. SQL text is always a constant, written in SQLite's dialect;
// values only ever go through bind().
// Two engines behind one API: sqlite3 (the default, embedded, catalog.sqlite in a dataset root) and a
// PostgreSQL server (Database::open_postgres; libpq in daemon/catalog/pg/pg_connection.h, the SQL turned
// into PostgreSQL's dialect in one place, daemon/catalog/pg/pg_dialect.h).
#pragma once
#include <map>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include <sqlite3.h>

#include "drivers/core/error.h"

namespace flarerig {

namespace pg {
class Connection;
class Query;
}  // namespace pg

using SqlValue = std::variant<std::nullptr_t, std::int64_t, double, std::string>;

class Statement {
 public:
  Statement(sqlite3* db, sqlite3_stmt* stmt, bool owned = true);
  explicit Statement(std::unique_ptr<pg::Query> query);
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  ~Statement();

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

  std::int64_t column_int(int col) const { return pg_ ? pg_column_int(col) : sqlite3_column_int64(stmt_, col); }
  double column_double(int col) const { return pg_ ? pg_column_double(col) : sqlite3_column_double(stmt_, col); }
  std::string column_text(int col) const;
  bool column_is_null(int col) const { return column_type(col) == SQLITE_NULL; }
  int column_type(int col) const {
    return pg_ ? pg_column_type(col) : sqlite3_column_type(stmt_, col);
  }  // SQLITE_INTEGER, SQLITE_FLOAT, ...
  SqlValue column_value(int col) const;
  int column_count() const;
  std::string column_name(int col) const;

 private:
  std::int64_t pg_column_int(int col) const;
  double pg_column_double(int col) const;
  int pg_column_type(int col) const;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
  std::unique_ptr<pg::Query> pg_;
  bool owned_ = true;
  Error bind_error_;
  bool bind_failed_ = false;
  void check_bind(int rc);
};

class Database {
 public:
  enum class Mode { ReadWrite, ReadOnly };
  enum class Engine { Sqlite, Postgres };
  static Result<Database> open(const std::filesystem::path& path, Mode mode = Mode::ReadWrite);
  // A connection to a PostgreSQL server (a postgresql:// URL); a ReadOnly one refuses every write.
  static Result<Database> open_postgres(const std::string& url, Mode mode = Mode::ReadWrite);
  Database(Database&& other) noexcept;
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  ~Database();

  Result<Statement> prepare(std::string_view sql);
  // For the hot INSERTs of the catalogue: compiled once per connection, reset after every use.
  // Constant SQL only; one live use of a given statement at a time.
  Result<Statement> prepare_cached(const char* sql);
  Status exec(std::string_view sql);  // constant SQL only (DDL, pragmas)
  Result<std::int64_t> query_int(std::string_view sql);
  std::int64_t last_insert_id() const;
  Engine engine() const { return pg_ ? Engine::Postgres : Engine::Sqlite; }
  // The sqlite3 handle; nullptr on PostgreSQL.
  sqlite3* handle() const { return db_; }
  pg::Connection* postgres() const { return pg_.get(); }
  Error last_error(std::string_view context) const;

 private:
  explicit Database(sqlite3* db);
  explicit Database(std::unique_ptr<pg::Connection> c);
  void finalize_cache();
  sqlite3* db_ = nullptr;
  std::unique_ptr<pg::Connection> pg_;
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
