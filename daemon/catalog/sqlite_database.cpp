// The SQLite engine: opening catalog.sqlite, statements, error codes, the engine's own checks.
#include "daemon/catalog/sqlite_database.h"

namespace flarerig {

SqliteStatement::~SqliteStatement() {
  if (owned_) {
    sqlite3_finalize(stmt_);
  } else {  // back into the cache, idle
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
}

void SqliteStatement::check_bind(int rc) {
  if (rc != SQLITE_OK && !bind_failed_) {
    bind_failed_ = true;
    bind_error_ = Error{ErrorCode::Internal, std::string("bind: ") + sqlite3_errmsg(db_), false};
  }
}

Result<bool> SqliteStatement::step() {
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

void SqliteStatement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_failed_ = false;
}

std::string SqliteStatement::column_text(int col) const {
  const unsigned char* t = sqlite3_column_text(stmt_, col);
  return t ? std::string(reinterpret_cast<const char*>(t), sqlite3_column_bytes(stmt_, col)) : std::string();
}

ColumnType SqliteStatement::column_type(int col) const {
  switch (sqlite3_column_type(stmt_, col)) {
    case SQLITE_INTEGER:
      return ColumnType::Integer;
    case SQLITE_FLOAT:
      return ColumnType::Float;
    case SQLITE_NULL:
      return ColumnType::Null;
    case SQLITE_BLOB:
      return ColumnType::Blob;
    default:
      return ColumnType::Text;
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
  return Database(std::make_unique<SqliteDatabase>(db));
}

SqliteDatabase::~SqliteDatabase() {
  for (auto& [_, st] : cache_) sqlite3_finalize(st);
  sqlite3_close_v2(db_);  // v2: never leaks a connection with live statements
}

Result<std::unique_ptr<StatementBackend>> SqliteDatabase::prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
  if (rc != SQLITE_OK) return fail(ErrorCode::BadInput, std::string("SQL error: ") + sqlite3_errmsg(db_));
  if (!stmt) return fail(ErrorCode::BadInput, "empty SQL statement");
  return std::make_unique<SqliteStatement>(db_, stmt, true);
}

Result<std::unique_ptr<StatementBackend>> SqliteDatabase::prepare_cached(const char* sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr) != SQLITE_OK || !stmt)
      return fail(ErrorCode::BadInput, std::string("SQL error: ") + sqlite3_errmsg(db_));
    it = cache_.emplace(sql, stmt).first;
  }
  return std::make_unique<SqliteStatement>(db_, it->second, false);
}

Status SqliteDatabase::exec(std::string_view sql) {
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

Result<std::vector<std::string>> SqliteDatabase::integrity_problems() {
  std::vector<std::string> problems;
  for (const char* pragma : {"PRAGMA integrity_check", "PRAGMA foreign_key_check"}) {
    auto st = prepare(pragma);
    if (!st) return std::unexpected(st.error());
    for (;;) {
      auto row = (*st)->step();
      if (!row) return std::unexpected(row.error());
      if (!*row) break;
      std::string line;
      for (int c = 0; c < (*st)->column_count(); ++c) line += (c ? " " : "") + (*st)->column_text(c);
      if (line != "ok") problems.push_back(std::string(pragma + 7) + ": " + line);
    }
  }
  return problems;
}

Result<std::int64_t> SqliteDatabase::schema_version() {
  auto st = prepare("PRAGMA user_version");
  if (!st) return std::unexpected(st.error());
  auto row = (*st)->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::NotFound, "PRAGMA user_version returned no row");
  return (*st)->column_int(0);
}

}  // namespace flarerig
