// Database / Statement / Transaction: the engine-neutral half, forwarding to the engine (database_backend.h).
#include "daemon/catalog/database.h"

#include "daemon/catalog/database_backend.h"

namespace flarerig {

Statement::Statement(std::unique_ptr<StatementBackend> impl) : impl_(std::move(impl)) {}
Statement::Statement(Statement&& other) noexcept = default;
Statement::~Statement() = default;

Statement& Statement::bind(int index, std::int64_t v) {
  impl_->bind_int(index, v);
  return *this;
}
Statement& Statement::bind(int index, double v) {
  impl_->bind_double(index, v);
  return *this;
}
Statement& Statement::bind(int index, std::string_view v) {
  impl_->bind_text(index, v);
  return *this;
}
Statement& Statement::bind(int index, std::nullptr_t) {
  impl_->bind_null(index);
  return *this;
}

Result<bool> Statement::step() { return impl_->step(); }

Status Statement::run() {
  for (;;) {
    auto r = step();
    if (!r) return std::unexpected(r.error());
    if (!*r) return {};
  }
}

void Statement::reset() { impl_->reset(); }
std::int64_t Statement::column_int(int col) const { return impl_->column_int(col); }
double Statement::column_double(int col) const { return impl_->column_double(col); }
std::string Statement::column_text(int col) const { return impl_->column_text(col); }
ColumnType Statement::column_type(int col) const { return impl_->column_type(col); }
int Statement::column_count() const { return impl_->column_count(); }
std::string Statement::column_name(int col) const { return impl_->column_name(col); }

SqlValue Statement::column_value(int col) const {
  switch (column_type(col)) {
    case ColumnType::Integer:
      return column_int(col);
    case ColumnType::Float:
      return column_double(col);
    case ColumnType::Null:
      return nullptr;
    default:
      return column_text(col);
  }
}

Database::Database(std::unique_ptr<DatabaseBackend> impl) : impl_(std::move(impl)) {}
Database::Database(Database&& other) noexcept = default;
Database& Database::operator=(Database&& other) noexcept = default;
Database::~Database() = default;

Result<Statement> Database::prepare(std::string_view sql) {
  auto st = impl_->prepare(sql);
  if (!st) return std::unexpected(st.error());
  return Statement(std::move(*st));
}

Result<Statement> Database::prepare_cached(const char* sql) {
  auto st = impl_->prepare_cached(sql);
  if (!st) return std::unexpected(st.error());
  return Statement(std::move(*st));
}

Status Database::exec(std::string_view sql) { return impl_->exec(sql); }
std::int64_t Database::last_insert_id() const { return impl_->last_insert_id(); }
Error Database::last_error(std::string_view context) const {
  return Error{ErrorCode::Internal, std::string(context) + ": " + impl_->last_message(), false};
}
Result<std::vector<std::string>> Database::integrity_problems() { return impl_->integrity_problems(); }
Result<std::int64_t> Database::schema_version() { return impl_->schema_version(); }
Status Database::stream_read_only(const std::string& sql, const SqlLimits& limits,
                                  const std::function<void(const std::vector<std::string>&)>& on_columns,
                                  const std::function<void(const std::vector<SqlValue>&)>& on_row) {
  return impl_->stream_read_only(sql, limits, on_columns, on_row);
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
  if (open_) (void)db_->exec("ROLLBACK");  // nothing to report to from a destructor: the caller saw the failure
}

Status Transaction::commit() {
  if (!open_) return fail(ErrorCode::Internal, "transaction already finished");
  auto s = db_->exec("COMMIT");
  if (s) open_ = false;
  return s;
}

}  // namespace flarerig
