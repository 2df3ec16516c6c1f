// The catalogue's database, one interface over two engines: a connection, prepared statements with bound
// parameters, and transactions that roll back unless committed. SQL text is always a constant, written in
// SQLite's dialect; values only ever go through bind().
// The engines are implementations of database_backend.h, each in its own files and the only code that
// includes its client library: SQLite (sqlite_database.*, the default, catalog.sqlite in a dataset root)
// and a PostgreSQL server (pg/pg_database.*, libpq; the SQL turned into PostgreSQL's in pg/pg_dialect.h).
// Callers never ask which engine they run on: what differs is a method here (integrity_problems(),
// schema_version(), stream_read_only()).
#pragma once
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig {

using SqlValue = std::variant<std::nullptr_t, std::int64_t, double, std::string>;

// The type of a result value (of this row: SQLite types values, not columns).
enum class ColumnType { Integer, Float, Text, Blob, Null };

class StatementBackend;
class DatabaseBackend;

class Statement {
 public:
  explicit Statement(std::unique_ptr<StatementBackend> impl);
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

  std::int64_t column_int(int col) const;
  double column_double(int col) const;
  std::string column_text(int col) const;
  bool column_is_null(int col) const { return column_type(col) == ColumnType::Null; }
  ColumnType column_type(int col) const;
  SqlValue column_value(int col) const;
  int column_count() const;
  std::string column_name(int col) const;

 private:
  std::unique_ptr<StatementBackend> impl_;
};

// The limits of a user's read-only query (`catalog sql`, queries.h stream_sql).
struct SqlLimits {
  std::chrono::milliseconds time{5000};
  std::int64_t max_bytes = 64 * 1024 * 1024;
};

class Database {
 public:
  enum class Mode { ReadWrite, ReadOnly };
  // SQLite: catalog.sqlite at `path` (sqlite_database.cpp).
  static Result<Database> open(const std::filesystem::path& path, Mode mode = Mode::ReadWrite);
  // A connection to a PostgreSQL server (a postgresql:// URL); a ReadOnly one refuses every write
  // (pg/pg_database.cpp).
  static Result<Database> open_postgres(const std::string& url, Mode mode = Mode::ReadWrite);
  explicit Database(std::unique_ptr<DatabaseBackend> impl);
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
  Error last_error(std::string_view context) const;

  // The engine's own consistency checks, one line per problem (SQLite: integrity_check and
  // foreign_key_check; a PostgreSQL server enforces its keys as it writes and checksums its pages itself,
  // so there is nothing for a client to re-check).
  Result<std::vector<std::string>> integrity_problems();
  // The catalogue schema version this database is at (SQLite: user_version; PostgreSQL: the shared schema's).
  Result<std::int64_t> schema_version();
  // One read-only query typed by a user, its rows streamed (the contract: queries.h stream_sql).
  Status stream_read_only(const std::string& sql, const SqlLimits& limits,
                          const std::function<void(const std::vector<std::string>& columns)>& on_columns,
                          const std::function<void(const std::vector<SqlValue>& row)>& on_row);

  DatabaseBackend& backend() { return *impl_; }  // for the engines' own code (pg/pg_database.h)

 private:
  std::unique_ptr<DatabaseBackend> impl_;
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
