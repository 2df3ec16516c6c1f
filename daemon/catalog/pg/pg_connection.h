// libpq under the PostgreSQL engine (pg_database.h) of Database / Statement (daemon/catalog/database.h),
// for a rig catalogue on a PostgreSQL server, and under the shared catalogue's own SQL (pg_native_query.h):
// one connection, parameters sent typed (int8, float8, text; NULL untyped), results read as text, errors
// mapped by SQLSTATE onto the same codes SQLite's give (a constraint or trigger -> BadInput, a lost server
// -> Disconnected, a serialisation failure -> Busy).
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/catalog/database.h"
#include "daemon/catalog/pg/pg_dialect.h"
#include "drivers/core/error.h"

struct pg_conn;
struct pg_result;

namespace flarerig::pg {

struct NativeResult;
class Connection;
Result<NativeResult> run_native(Connection& c, std::string_view sql,
                                const std::vector<std::optional<std::string>>& params);

class Connection {
 public:
  static Result<std::unique_ptr<Connection>> connect(const std::string& url);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Constant SQL (DDL, SET, BEGIN / COMMIT / ROLLBACK). Transactions do not nest. A COMMIT of a
  // transaction the server aborted is an error; one whose reply is lost with the connection asks the
  // server (a new connection) whether it committed, and reports what it did.
  Status exec(std::string_view sqlite_sql);
  // BEGIN IMMEDIATE also takes this advisory lock for the transaction (a writable rig catalogue: one
  // writer of the rig at a time, as SQLite's BEGIN IMMEDIATE).
  void set_writer_lock(std::int64_t key) { writer_lock_ = key; }
  // A session setting (SET search_path ..., SET default_transaction_read_only ...): run now, and again
  // after a reconnect.
  Status set_session(const std::string& sql);
  std::int64_t last_insert_id() const { return last_insert_id_; }
  // Tables (views) with an id column: their INSERTs return it (pg_dialect.h).
  std::set<std::string, std::less<>>& id_tables() { return id_tables_; }
  // The PostgreSQL text of a constant SQL literal, translated once per connection (keyed by its address,
  // as Database::prepare_cached keys SQLite's statements) and run as a server-side prepared statement:
  // parsed and planned once, not on every insert.
  const TranslatedSql& translated(const char* sqlite_sql);
  pg_conn* raw() const { return conn_; }
  // How many server sessions this connection has opened (1, plus one per reconnect): a session-level
  // advisory lock or setting taken in one session is gone in the next.
  std::uint64_t server_sessions() const { return server_sessions_; }
  std::string message() const;

 private:
  friend class Query;
  friend Result<NativeResult> run_native(Connection&, std::string_view, const std::vector<std::optional<std::string>>&);
  explicit Connection(pg_conn* c) : conn_(c) {}
  // Before each statement. A lost connection (a server restart, a cut network) is opened again and its
  // session settings replayed, so a daemon resumes without a restart once the server is back. A
  // transaction open when it was lost is gone on the server: every statement fails until the caller's
  // ROLLBACK (its COMMIT fails too), so nothing after the loss can run outside the transaction it meant.
  Status ready();
  pg_result* run(const char* sql);  // PQexec; a Disconnected failure marks the connection lost
  Status begin(bool immediate);
  Status commit();
  Status commit_outcome(const std::string& xid);
  Status rollback();
  pg_conn* conn_;
  std::optional<std::int64_t> writer_lock_;
  std::vector<std::string> session_;
  bool in_transaction_ = false, transaction_lost_ = false, lost_ = false;
  std::uint64_t server_sessions_ = 1;
  std::int64_t last_insert_id_ = 0;
  std::set<std::string, std::less<>> id_tables_;
  std::map<const char*, TranslatedSql> translated_;
  std::set<std::string, std::less<>> prepared_;  // on the server now (a reconnect forgets them)
};

// One statement: bound values, run on the first step(), rows read from the result. Values go as text:
// typed int8 / float8 / text for a statement prepared here, or typed by the server from where they go
// (the column) for the cached, server-side prepared ones; so a double bound into an integer column is
// rounded by the first kind and refused by the second, where SQLite stores it as it is. The catalogue
// binds each column's own type. The whole result is read before the first row (no single-row mode), so
// `catalog sql --max-bytes` bounds what is printed, not what libpq holds.
class Query {
 public:
  Query(Connection& c, std::string_view sqlite_sql);
  Query(Connection& c, const TranslatedSql& sql);
  ~Query();
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;

  void bind_int(int index, std::int64_t v);
  void bind_double(int index, double v);
  void bind_text(int index, std::string_view v);
  void bind_null(int index);
  Result<bool> step();
  void reset();

  std::int64_t column_int(int col) const;
  double column_double(int col) const;
  std::string column_text(int col) const;
  bool column_is_null(int col) const;
  ColumnType column_type(int col) const;
  // Before the first step(), these run the statement with the values bound so far (SQLite knows its
  // columns once prepared; PostgreSQL once it has run).
  int column_count() const;
  std::string column_name(int col) const;

 private:
  void slot(int index);
  Status execute() const;
  Connection& conn_;
  std::string sql_, prepared_name_;
  bool returns_id_ = false;
  std::vector<std::optional<std::string>> values_;
  std::vector<unsigned> types_;
  mutable pg_result* result_ = nullptr;
  mutable std::optional<Error> failed_;  // execute() failed: step() returns it
  mutable int row_ = -1;
  mutable int rows_ = 0;
};

// The Error for a failed libpq result (SQLSTATE -> ErrorCode).
Error result_error(const pg_result* r, const std::string& fallback);

}  // namespace flarerig::pg
