// The SQLite engine under Database (database_backend.h): error translation, busy timeout, binding, a cache
// of prepared statements for the hot INSERTs. The only catalogue code that includes <sqlite3.h>.
#pragma once
#include <map>

#include <sqlite3.h>

#include "daemon/catalog/database_backend.h"

namespace flarerig {

class SqliteStatement : public StatementBackend {
 public:
  // owned: finalized when done; else a cached statement, reset and left in the cache.
  SqliteStatement(sqlite3* db, sqlite3_stmt* stmt, bool owned) : db_(db), stmt_(stmt), owned_(owned) {}
  ~SqliteStatement() override;
  void bind_int(int index, std::int64_t v) override { check_bind(sqlite3_bind_int64(stmt_, index, v)); }
  void bind_double(int index, double v) override { check_bind(sqlite3_bind_double(stmt_, index, v)); }
  void bind_text(int index, std::string_view v) override {
    check_bind(sqlite3_bind_text(stmt_, index, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  void bind_null(int index) override { check_bind(sqlite3_bind_null(stmt_, index)); }
  Result<bool> step() override;
  void reset() override;
  std::int64_t column_int(int col) const override { return sqlite3_column_int64(stmt_, col); }
  double column_double(int col) const override { return sqlite3_column_double(stmt_, col); }
  std::string column_text(int col) const override;
  ColumnType column_type(int col) const override;
  int column_count() const override { return sqlite3_column_count(stmt_); }
  std::string column_name(int col) const override { return sqlite3_column_name(stmt_, col); }

 private:
  void check_bind(int rc);
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  bool owned_;
  Error bind_error_;
  bool bind_failed_ = false;
};

class SqliteDatabase : public DatabaseBackend {
 public:
  explicit SqliteDatabase(sqlite3* db) : db_(db) {}
  ~SqliteDatabase() override;
  SqliteDatabase(const SqliteDatabase&) = delete;
  SqliteDatabase& operator=(const SqliteDatabase&) = delete;

  Result<std::unique_ptr<StatementBackend>> prepare(std::string_view sql) override;
  Result<std::unique_ptr<StatementBackend>> prepare_cached(const char* sql) override;
  Status exec(std::string_view sql) override;
  std::int64_t last_insert_id() const override { return sqlite3_last_insert_rowid(db_); }
  std::string last_message() const override { return sqlite3_errmsg(db_); }
  Result<std::vector<std::string>> integrity_problems() override;
  Result<std::int64_t> schema_version() override;
  // sqlite_read_only_query.cpp
  Status stream_read_only(const std::string& sql, const SqlLimits& limits,
                          const std::function<void(const std::vector<std::string>&)>& on_columns,
                          const std::function<void(const std::vector<SqlValue>&)>& on_row) override;

 private:
  sqlite3* db_;
  std::map<const char*, sqlite3_stmt*> cache_;  // keyed by the literal's address
};

}  // namespace flarerig
