// What a catalogue engine implements under Database / Statement (database.h): SQLite in sqlite_database.*,
// PostgreSQL in pg/pg_database.*. Only the engines and database.cpp include this.
#pragma once
#include "daemon/catalog/database.h"

namespace flarerig {

class StatementBackend {
 public:
  virtual ~StatementBackend() = default;
  virtual void bind_int(int index, std::int64_t v) = 0;
  virtual void bind_double(int index, double v) = 0;
  virtual void bind_text(int index, std::string_view v) = 0;
  virtual void bind_null(int index) = 0;
  virtual Result<bool> step() = 0;
  virtual void reset() = 0;
  virtual std::int64_t column_int(int col) const = 0;
  virtual double column_double(int col) const = 0;
  virtual std::string column_text(int col) const = 0;
  virtual ColumnType column_type(int col) const = 0;
  virtual int column_count() const = 0;
  virtual std::string column_name(int col) const = 0;
};

class DatabaseBackend {
 public:
  virtual ~DatabaseBackend() = default;
  virtual Result<std::unique_ptr<StatementBackend>> prepare(std::string_view sql) = 0;
  virtual Result<std::unique_ptr<StatementBackend>> prepare_cached(const char* sql) = 0;
  virtual Status exec(std::string_view sql) = 0;
  virtual std::int64_t last_insert_id() const = 0;
  virtual std::string last_message() const = 0;
  virtual Result<std::vector<std::string>> integrity_problems() = 0;
  virtual Result<std::int64_t> schema_version() = 0;
  virtual Status stream_read_only(const std::string& sql, const SqlLimits& limits,
                                  const std::function<void(const std::vector<std::string>&)>& on_columns,
                                  const std::function<void(const std::vector<SqlValue>&)>& on_row) = 0;
};

}  // namespace flarerig
