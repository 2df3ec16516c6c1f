// libpq: connect, typed parameters, text results, SQLSTATE -> ErrorCode.
#include "daemon/catalog/pg/pg_connection.h"

#include <cstdlib>
#include <cstring>

#include <unistd.h>

#include <libpq-fe.h>

namespace flarerig::pg {
namespace {

// pg_type.h's OIDs (the server headers are not installed).
constexpr Oid kBool = 16, kInt8 = 20, kInt2 = 21, kInt4 = 23, kText = 25, kOid = 26, kFloat4 = 700, kFloat8 = 701,
              kNumeric = 1700;

std::string trimmed(const char* s) {
  std::string m = s ? s : "";
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  return m;
}

}  // namespace

Error result_error(const pg_result* r, const std::string& fallback) {
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string sqlstate = state ? state : "";
  std::string msg = r ? trimmed(PQresultErrorField(r, PG_DIAG_MESSAGE_PRIMARY)) : "";
  if (msg.empty()) msg = fallback;
  // 23: integrity constraint; P0001: a trigger's RAISE EXCEPTION (SQLite's RAISE(ABORT)); 22: bad data;
  // 25006: a write on a read-only connection; 42: the SQL itself (SQLite reports it when preparing).
  if (sqlstate.starts_with("23") || sqlstate == "P0001" || sqlstate.starts_with("22") || sqlstate == "25006" ||
      sqlstate.starts_with("42"))
    return {ErrorCode::BadInput, sqlstate.starts_with("42") ? "SQL error: " + msg : msg, false};
  if (sqlstate == "40001" || sqlstate == "40P01" || sqlstate == "55P03") return {ErrorCode::Busy, msg, true};
  if (sqlstate.empty() || (sqlstate.starts_with("08") && sqlstate != "08P01") || sqlstate.starts_with("57P"))
    return {ErrorCode::Disconnected, "the catalogue's PostgreSQL server: " + msg, true};
  return {ErrorCode::Internal, msg, false};
}

Result<std::unique_ptr<Connection>> Connection::connect(const std::string& url) {
  // Defaults the URL may override: an unreachable server is reported within 10 s, and a dead peer on a
  // TCP connection is noticed within about a minute, not after the kernel's two hours.
  const char* keys[] = {"connect_timeout", "keepalives", "keepalives_idle", "keepalives_interval", "keepalives_count",
                        "dbname",          nullptr};
  const char* values[] = {"10", "1", "30", "10", "3", url.c_str(), nullptr};
  PGconn* c = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  if (!c || PQstatus(c) != CONNECTION_OK) {
    std::string msg = c ? trimmed(PQerrorMessage(c)) : "out of memory";
    PQfinish(c);
    return fail(ErrorCode::Disconnected, "cannot connect to the catalogue's PostgreSQL server: " + msg, true);
  }
  // Notices (e.g. "schema already exists, skipping") are not the operator's business.
  PQsetNoticeProcessor(
      c, [](void*, const char*) {}, nullptr);
  return std::unique_ptr<Connection>(new Connection(c));
}

Connection::~Connection() { PQfinish(conn_); }

std::string Connection::message() const { return trimmed(PQerrorMessage(conn_)); }

Status Connection::ready() {
  // libpq does not always mark a connection bad when the server went away mid-request: a statement that
  // failed as Disconnected marks it here.
  if (PQstatus(conn_) == CONNECTION_OK && !lost_) {
    if (transaction_lost_)
      return fail(ErrorCode::Disconnected,
                  "the connection to the catalogue's PostgreSQL server was lost inside a transaction; "
                  "nothing of it was committed",
                  true);
    return {};
  }
  PQreset(conn_);
  ++server_sessions_;
  lost_ = false;
  prepared_.clear();  // a new server session: its prepared statements are gone
  if (PQstatus(conn_) != CONNECTION_OK)
    return fail(ErrorCode::Disconnected, "the catalogue's PostgreSQL server: " + message(), true);
  for (const auto& sql : session_) {
    PGresult* r = PQexec(conn_, sql.c_str());
    const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    Error e = ok ? Error{} : result_error(r, message());
    PQclear(r);
    if (!ok) {
      lost_ = true;  // never run on a session without its settings (search_path, read-only): reset again next time
      return std::unexpected(e);
    }
  }
  if (in_transaction_) {
    transaction_lost_ = true;
    return ready();
  }
  return {};
}

Status Connection::set_session(const std::string& sql) {
  if (auto s = exec(sql); !s) return s;
  session_.push_back(sql);
  return {};
}

PGresult* Connection::run(const char* sql) {
  PGresult* r = PQexec(conn_, sql);
  const ExecStatusType st = PQresultStatus(r);
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK && result_error(r, message()).code == ErrorCode::Disconnected)
    lost_ = true;
  return r;
}

Status Connection::begin(bool immediate) {
  if (in_transaction_)
    return fail(ErrorCode::Internal, "BEGIN inside a transaction: flarerig's transactions do not nest");
  if (auto s = ready(); !s) return s;
  PGresult* r = run("BEGIN");
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  Error e = ok ? Error{} : result_error(r, message());
  PQclear(r);
  if (!ok) return std::unexpected(e);
  in_transaction_ = true;
  if (immediate && writer_lock_) {
    // SQLite's BEGIN IMMEDIATE: one writer of this rig at a time (the daemon, a CLI command that writes),
    // so a read-then-write in a transaction stays atomic. Released at COMMIT / ROLLBACK.
    const std::string lock = "SELECT pg_advisory_xact_lock(" + std::to_string(*writer_lock_) + ")";
    PGresult* l = run(lock.c_str());
    const bool locked = PQresultStatus(l) == PGRES_TUPLES_OK;
    Error le = locked ? Error{} : result_error(l, message());
    PQclear(l);
    if (!locked) {
      (void)rollback();
      return std::unexpected(le);
    }
  }
  return {};
}

Status Connection::rollback() {
  if (!in_transaction_) return {};
  in_transaction_ = false;
  const bool gone = transaction_lost_ || lost_ || PQstatus(conn_) != CONNECTION_OK;
  transaction_lost_ = false;
  if (gone) return {};  // the server dropped the transaction with the connection
  PGresult* r = run("ROLLBACK");
  PQclear(r);  // if this fails the connection is gone, and with it the transaction
  return {};
}

Status Connection::commit() {
  if (!in_transaction_) return fail(ErrorCode::Internal, "COMMIT outside a transaction");
  if (transaction_lost_ || lost_ || PQstatus(conn_) != CONNECTION_OK) {
    in_transaction_ = transaction_lost_ = false;
    return fail(ErrorCode::Disconnected,
                "COMMIT: the connection to the catalogue's PostgreSQL server was lost inside the "
                "transaction; nothing of it was committed",
                true);
  }
  // The transaction's id if it wrote anything: how to learn a COMMIT's outcome if its reply is lost.
  std::string xid;
  {
    PGresult* r = run("SELECT pg_current_xact_id_if_assigned()::text");
    if (PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1 && !PQgetisnull(r, 0, 0)) xid = PQgetvalue(r, 0, 0);
    PQclear(r);  // failing here (an aborted transaction) leaves it to COMMIT to say so
  }
  PGresult* r = run("COMMIT");
  in_transaction_ = false;
  const ExecStatusType st = PQresultStatus(r);
  if (st == PGRES_COMMAND_OK) {
    // COMMIT in an aborted transaction "succeeds" as ROLLBACK: the commit did not happen.
    const bool rolled_back = std::strcmp(PQcmdStatus(r), "ROLLBACK") == 0;
    PQclear(r);
    if (rolled_back)
      return fail(ErrorCode::Internal, "COMMIT: the server had aborted the transaction; nothing was committed");
    return {};
  }
  Error e = result_error(r, message());
  PQclear(r);
  if (e.code != ErrorCode::Disconnected || xid.empty()) return std::unexpected(e);
  return commit_outcome(xid);
}

Status Connection::commit_outcome(const std::string& xid) {
  // The reply to COMMIT was lost with the connection: the server may have committed. Ask it, on a new
  // connection, rather than let the caller retry a step that is already durable.
  for (int attempt = 0; attempt < 3; ++attempt) {
    if (auto s = ready(); !s) {
      ::usleep(200'000);
      continue;
    }
    const std::string q = "SELECT coalesce(pg_xact_status('" + xid + "'::xid8), 'aborted')";
    PGresult* r = run(q.c_str());
    const bool ok = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1;
    const std::string state = ok ? PQgetvalue(r, 0, 0) : "";
    PQclear(r);
    if (state == "committed") return {};
    if (state == "aborted")
      return fail(ErrorCode::Disconnected,
                  "COMMIT: the connection to the catalogue's PostgreSQL server was lost at the commit; "
                  "the server did not commit it",
                  true);
  }
  return fail(ErrorCode::Internal,
              "COMMIT: the connection to the catalogue's PostgreSQL server was lost at the commit and the server "
              "cannot be asked whether it committed: restart flarerigd once the server is back (it resumes "
              "from the durable cursor)",
              false);
}

Status Connection::exec(std::string_view sqlite_sql) {
  const TranslatedSql t = to_postgres(sqlite_sql, {});
  if (t.text.empty()) return {};
  if (t.text == "BEGIN") return begin(t.begin_immediate);
  if (t.text == "COMMIT") return commit();
  if (t.text == "ROLLBACK") return rollback();
  if (auto s = ready(); !s) return s;
  PGresult* r = run(t.text.c_str());
  const ExecStatusType st = PQresultStatus(r);
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
    Error e = result_error(r, message());
    PQclear(r);
    return std::unexpected(e);
  }
  PQclear(r);
  return {};
}

const TranslatedSql& Connection::translated(const char* sqlite_sql) {
  auto it = translated_.find(sqlite_sql);
  if (it == translated_.end()) {
    TranslatedSql t = to_postgres(sqlite_sql, id_tables_);
    t.prepared_name = "flarerig_" + std::to_string(translated_.size() + 1);
    it = translated_.emplace(sqlite_sql, std::move(t)).first;
  }
  return it->second;
}

Query::Query(Connection& c, std::string_view sqlite_sql) : Query(c, to_postgres(sqlite_sql, c.id_tables())) {}

Query::Query(Connection& c, const TranslatedSql& t)
    : conn_(c), sql_(t.text), prepared_name_(t.prepared_name), returns_id_(t.returns_id) {
  values_.resize(static_cast<size_t>(t.parameters));
  types_.assign(static_cast<size_t>(t.parameters), 0);
}

Query::~Query() { PQclear(result_); }

void Query::slot(int index) {
  if (index > static_cast<int>(values_.size())) {
    values_.resize(static_cast<size_t>(index));
    types_.resize(static_cast<size_t>(index), 0);
  }
}

void Query::bind_int(int index, std::int64_t v) {
  slot(index);
  values_[index - 1] = std::to_string(v);
  types_[index - 1] = kInt8;
}
void Query::bind_double(int index, double v) {
  slot(index);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  values_[index - 1] = buf;
  types_[index - 1] = kFloat8;
}
void Query::bind_text(int index, std::string_view v) {
  slot(index);
  values_[index - 1] = std::string(v);
  types_[index - 1] = kText;
}
void Query::bind_null(int index) {
  slot(index);
  values_[index - 1].reset();
  types_[index - 1] = 0;
}

Status Query::execute() const {
  if (result_) return {};
  if (failed_) return std::unexpected(*failed_);
  if (auto s = conn_.ready(); !s) {
    failed_ = s.error();
    return std::unexpected(*failed_);
  }
  std::vector<const char*> ptrs(values_.size());
  for (size_t i = 0; i < values_.size(); ++i) ptrs[i] = values_[i] ? values_[i]->c_str() : nullptr;
  if (!prepared_name_.empty() && !conn_.prepared_.contains(prepared_name_)) {
    // Parameter types from the statement itself (the columns they go into), as SQLite binds them.
    PGresult* p =
        PQprepare(conn_.conn_, prepared_name_.c_str(), sql_.c_str(), static_cast<int>(values_.size()), nullptr);
    const bool ok = PQresultStatus(p) == PGRES_COMMAND_OK;
    if (!ok) failed_ = result_error(p, conn_.message());
    PQclear(p);
    if (!ok && failed_->code == ErrorCode::Disconnected) conn_.lost_ = true;
    if (!ok) return std::unexpected(*failed_);
    conn_.prepared_.insert(prepared_name_);
  }
  result_ = prepared_name_.empty() ? PQexecParams(conn_.conn_, sql_.c_str(), static_cast<int>(values_.size()),
                                                  types_.data(), ptrs.data(), nullptr, nullptr, 0)
                                   : PQexecPrepared(conn_.conn_, prepared_name_.c_str(),
                                                    static_cast<int>(values_.size()), ptrs.data(), nullptr, nullptr, 0);
  const ExecStatusType st = PQresultStatus(result_);
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
    failed_ = result_error(result_, conn_.message());
    if (failed_->code == ErrorCode::Disconnected) conn_.lost_ = true;
    PQclear(result_);
    result_ = nullptr;
    return std::unexpected(*failed_);
  }
  rows_ = PQntuples(result_);
  row_ = -1;
  if (returns_id_) {  // the appended RETURNING id: the insert id, not a row for the caller
    if (rows_ > 0) conn_.last_insert_id_ = std::strtoll(PQgetvalue(result_, rows_ - 1, 0), nullptr, 10);
    rows_ = 0;
  }
  return {};
}

Result<bool> Query::step() {
  if (auto s = execute(); !s) return std::unexpected(s.error());
  if (row_ + 1 >= rows_) {
    row_ = rows_;
    return false;
  }
  ++row_;
  return true;
}

void Query::reset() {
  PQclear(result_);
  result_ = nullptr;
  failed_.reset();
  row_ = -1;
  rows_ = 0;
  for (auto& v : values_) v.reset();
  std::fill(types_.begin(), types_.end(), 0u);
}

std::int64_t Query::column_int(int col) const {
  if (!result_ || PQgetisnull(result_, row_, col)) return 0;
  const char* v = PQgetvalue(result_, row_, col);
  if (PQftype(result_, col) == kBool) return v[0] == 't' ? 1 : 0;
  const Oid type = PQftype(result_, col);
  if (type == kFloat8 || type == kFloat4 || type == kNumeric) return static_cast<std::int64_t>(std::strtod(v, nullptr));
  return std::strtoll(v, nullptr, 10);
}

double Query::column_double(int col) const {
  if (!result_ || PQgetisnull(result_, row_, col)) return 0.0;
  const char* v = PQgetvalue(result_, row_, col);
  if (PQftype(result_, col) == kBool) return v[0] == 't' ? 1.0 : 0.0;
  return std::strtod(v, nullptr);
}

std::string Query::column_text(int col) const {
  if (!result_ || PQgetisnull(result_, row_, col)) return {};
  if (PQftype(result_, col) == kBool) return PQgetvalue(result_, row_, col)[0] == 't' ? "1" : "0";
  return std::string(PQgetvalue(result_, row_, col), static_cast<size_t>(PQgetlength(result_, row_, col)));
}

bool Query::column_is_null(int col) const { return !result_ || PQgetisnull(result_, row_, col); }

ColumnType Query::column_type(int col) const {
  if (column_is_null(col)) return ColumnType::Null;
  switch (PQftype(result_, col)) {
    case kBool:
    case kInt2:
    case kInt4:
    case kInt8:
    case kOid:
      return ColumnType::Integer;
    case kFloat4:
    case kFloat8:
      return ColumnType::Float;
    case kNumeric:
      return std::strpbrk(PQgetvalue(result_, row_, col), ".eEN") ? ColumnType::Float
                                                                  : ColumnType::Integer;  // sum(bigint)
    default:
      return ColumnType::Text;
  }
}

int Query::column_count() const { return execute() ? PQnfields(result_) : 0; }
std::string Query::column_name(int col) const { return execute() ? PQfname(result_, col) : ""; }

}  // namespace flarerig::pg
