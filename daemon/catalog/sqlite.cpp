// The catalogue database: sqlite3 (error translation, busy timeout, binding, transactions), or the same
// calls passed to a PostgreSQL connection (pg::Connection / pg::Query).
#include "daemon/catalog/sqlite.h"

#include "daemon/catalog/pg/pg_connection.h"

namespace flarerig {

Statement::Statement(sqlite3* db, sqlite3_stmt* stmt, bool owned) : db_(db), stmt_(stmt), owned_(owned) {}
Statement::Statement(std::unique_ptr<pg::Query> query) : pg_(std::move(query)) {}

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), pg_(std::move(other.pg_)), owned_(other.owned_) {
  other.stmt_ = nullptr;
}

Statement::~Statement() {
  if (pg_) return;
  if (owned_)
    sqlite3_finalize(stmt_);
  else if (stmt_) {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }  // back into the cache, idle
}

std::int64_t Statement::pg_column_int(int col) const { return pg_->column_int(col); }
double Statement::pg_column_double(int col) const { return pg_->column_double(col); }
int Statement::pg_column_type(int col) const { return pg_->column_type(col); }
int Statement::column_count() const { return pg_ ? pg_->column_count() : sqlite3_column_count(stmt_); }
std::string Statement::column_name(int col) const {
  return pg_ ? pg_->column_name(col) : sqlite3_column_name(stmt_, col);
}

void Statement::check_bind(int rc) {
  if (rc != SQLITE_OK && !bind_failed_) {
    bind_failed_ = true;
    bind_error_ = Error{ErrorCode::Internal, std::string("bind: ") + sqlite3_errmsg(db_), false};
  }
}

Statement& Statement::bind(int index, std::int64_t v) {
  if (pg_)
    pg_->bind_int(index, v);
  else
    check_bind(sqlite3_bind_int64(stmt_, index, v));
  return *this;
}
Statement& Statement::bind(int index, double v) {
  if (pg_)
    pg_->bind_double(index, v);
  else
    check_bind(sqlite3_bind_double(stmt_, index, v));
  return *this;
}
Statement& Statement::bind(int index, std::string_view v) {
  if (pg_)
    pg_->bind_text(index, v);
  else
    check_bind(sqlite3_bind_text(stmt_, index, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  return *this;
}
Statement& Statement::bind(int index, std::nullptr_t) {
  if (pg_)
    pg_->bind_null(index);
  else
    check_bind(sqlite3_bind_null(stmt_, index));
  return *this;
}

Result<bool> Statement::step() {
  if (pg_) return pg_->step();
  if (bind_failed_) return std::unexpected(bind_error_);
  int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  ErrorCode code = (rc == SQLITE_BUSY || rc == SQLITE_LOCKED)  ? ErrorCode::Busy
                   : (rc == SQLITE_CONSTRAINT)                 ? ErrorCode::BadInput
                   : (rc == SQLITE_READONLY)                   ? ErrorCode::BadInput
                   : (rc == SQLITE_FULL || rc == SQLITE_IOERR) ? ErrorCode::Io
                                                               : ErrorCode::Internal;
  return fail(code, sqlite3_errmsg(db_), code == ErrorCode::Busy);
}

Status Statement::run() {
  for (;;) {
    auto r = step();
    if (!r) return std::unexpected(r.error());
    if (!*r) return {};
  }
}

void Statement::reset() {
  if (pg_) return pg_->reset();
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_failed_ = false;
}

std::string Statement::column_text(int col) const {
  if (pg_) return pg_->column_text(col);
  const unsigned char* t = sqlite3_column_text(stmt_, col);
  return t ? std::string(reinterpret_cast<const char*>(t), sqlite3_column_bytes(stmt_, col)) : std::string();
}

SqlValue Statement::column_value(int col) const {
  switch (column_type(col)) {
    case SQLITE_INTEGER:
      return column_int(col);
    case SQLITE_FLOAT:
      return column_double(col);
    case SQLITE_NULL:
      return nullptr;
    default:
      return column_text(col);
  }
}

Result<Database> Database::open(const std::filesystem::path& path, Mode mode) {
  sqlite3* db = nullptr;
  int flags = mode == Mode::ReadOnly ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  int rc = sqlite3_open_v2(path.c_str(), &db, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return fail(rc == SQLITE_CANTOPEN ? ErrorCode::NotFound : ErrorCode::Io,
                "cannot open " + path.string() + ": " + msg);
  }
  sqlite3_busy_timeout(db, 5000);
  sqlite3_extended_result_codes(db, 0);
  return Database(db);
}

Result<Database> Database::open_postgres(const std::string& url, Mode mode) {
  auto c = pg::Connection::connect(url);
  if (!c) return std::unexpected(c.error());
  if (mode == Mode::ReadOnly) {
    if (auto s = (*c)->set_session("SET default_transaction_read_only = on"); !s) return std::unexpected(s.error());
  }
  return Database(std::move(*c));
}

Database::Database(sqlite3* db) : db_(db) {}
Database::Database(std::unique_ptr<pg::Connection> c) : pg_(std::move(c)) {}

Database::Database(Database&& other) noexcept
    : db_(other.db_), pg_(std::move(other.pg_)), cache_(std::move(other.cache_)) {
  other.db_ = nullptr;
  other.cache_.clear();
}

std::int64_t Database::last_insert_id() const { return pg_ ? pg_->last_insert_id() : sqlite3_last_insert_rowid(db_); }

void Database::finalize_cache() {
  for (auto& [_, st] : cache_) sqlite3_finalize(st);
  cache_.clear();
}

Database& Database::operator=(Database&& other) noexcept {
  if (this != &other) {
    finalize_cache();
    sqlite3_close_v2(db_);
    db_ = other.db_;
    pg_ = std::move(other.pg_);
    cache_ = std::move(other.cache_);
    other.db_ = nullptr;
    other.cache_.clear();
  }
  return *this;
}

Database::~Database() {
  finalize_cache();
  sqlite3_close_v2(db_);  // v2: never leaks a connection with live statements
}

Result<Statement> Database::prepare_cached(const char* sql) {
  if (pg_) return Statement(std::make_unique<pg::Query>(*pg_, pg_->translated(sql)));
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr) != SQLITE_OK || !stmt)
      return fail(ErrorCode::BadInput, std::string("SQL error: ") + sqlite3_errmsg(db_));
    it = cache_.emplace(sql, stmt).first;
  }
  return Statement(db_, it->second, false);
}

Error Database::last_error(std::string_view context) const {
  if (pg_) return Error{ErrorCode::Internal, std::string(context) + ": " + pg_->message(), false};
  return Error{ErrorCode::Internal, std::string(context) + ": " + sqlite3_errmsg(db_), false};
}

Result<Statement> Database::prepare(std::string_view sql) {
  if (pg_) return Statement(std::make_unique<pg::Query>(*pg_, sql));
  sqlite3_stmt* stmt = nullptr;
  int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
  if (rc != SQLITE_OK) return fail(ErrorCode::BadInput, std::string("SQL error: ") + sqlite3_errmsg(db_));
  if (!stmt) return fail(ErrorCode::BadInput, "empty SQL statement");
  return Statement(db_, stmt);
}

Status Database::exec(std::string_view sql) {
  if (pg_) return pg_->exec(sql);
  char* err = nullptr;
  std::string text(sql);
  int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    return fail(rc == SQLITE_BUSY ? ErrorCode::Busy : ErrorCode::Internal, msg, rc == SQLITE_BUSY);
  }
  return {};
}

Result<std::int64_t> Database::query_int(std::string_view sql) {
  auto st = prepare(sql);
  if (!st) return std::unexpected(st.error());
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::NotFound, "query returned no row");
  return st->column_int(0);
}

Result<Transaction> Transaction::begin(Database& db) {
  if (auto s = db.exec("BEGIN IMMEDIATE"); !s) return std::unexpected(s.error());
  return Transaction(db);
}

Transaction::~Transaction() {
  if (open_) (void)db_->exec("ROLLBACK");
}

Status Transaction::commit() {
  if (!open_) return fail(ErrorCode::Internal, "transaction already finished");
  auto s = db_->exec("COMMIT");
  if (s) open_ = false;
  return s;
}

}  // namespace flarerig
