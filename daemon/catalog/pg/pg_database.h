// The PostgreSQL engine under Database (database_backend.h): the calls passed to one libpq connection
// (pg_connection.h), the SQL turned into PostgreSQL's dialect on the way (pg_dialect.h).
#pragma once
#include <memory>
#include <optional>

#include "daemon/catalog/database_backend.h"
#include "daemon/catalog/pg/pg_connection.h"

namespace flarerig::pg {

class PostgresStatement : public StatementBackend {
 public:
  explicit PostgresStatement(std::unique_ptr<Query> q) : q_(std::move(q)) {}
  void bind_int(int index, std::int64_t v) override { q_->bind_int(index, v); }
  void bind_double(int index, double v) override { q_->bind_double(index, v); }
  void bind_text(int index, std::string_view v) override { q_->bind_text(index, v); }
  void bind_null(int index) override { q_->bind_null(index); }
  Result<bool> step() override { return q_->step(); }
  void reset() override { q_->reset(); }
  std::int64_t column_int(int col) const override { return q_->column_int(col); }
  double column_double(int col) const override { return q_->column_double(col); }
  std::string column_text(int col) const override { return q_->column_text(col); }
  ColumnType column_type(int col) const override { return q_->column_type(col); }
  int column_count() const override { return q_->column_count(); }
  std::string column_name(int col) const override { return q_->column_name(col); }

 private:
  std::unique_ptr<Query> q_;
};

class PostgresDatabase : public DatabaseBackend {
 public:
  explicit PostgresDatabase(std::unique_ptr<Connection> c) : conn_(std::move(c)) {}
  Result<std::unique_ptr<StatementBackend>> prepare(std::string_view sql) override {
    return std::make_unique<PostgresStatement>(std::make_unique<Query>(*conn_, sql));
  }
  Result<std::unique_ptr<StatementBackend>> prepare_cached(const char* sql) override {
    return std::make_unique<PostgresStatement>(std::make_unique<Query>(*conn_, conn_->translated(sql)));
  }
  Status exec(std::string_view sql) override { return conn_->exec(sql); }
  std::int64_t last_insert_id() const override { return conn_->last_insert_id(); }
  std::string last_message() const override { return conn_->message(); }
  Result<std::vector<std::string>> integrity_problems() override { return std::vector<std::string>{}; }
  Result<std::int64_t> schema_version() override;
  // pg_read_only_query.cpp
  Status stream_read_only(const std::string& sql, const SqlLimits& limits,
                          const std::function<void(const std::vector<std::string>&)>& on_columns,
                          const std::function<void(const std::vector<SqlValue>&)>& on_row) override;
  Connection& connection() { return *conn_; }

 private:
  std::unique_ptr<Connection> conn_;
};

// A rig's catalogue on the server lives in its own schema of views (rig_catalog.cpp): from now on (and after
// a reconnect) `db` reads and writes there (search_path; `and_public` adds the shared tables behind it),
// INSERTs into its views with an id column return the id, and with a writer_lock a BEGIN IMMEDIATE takes
// that advisory lock (one writer of the rig at a time). `db` must be a PostgreSQL one.
Status enter_rig_schema(Database& db, const std::string& schema, bool and_public,
                        std::optional<std::int64_t> writer_lock);

}  // namespace flarerig::pg
