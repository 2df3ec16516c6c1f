// `catalog sql` on PostgreSQL (the contract: queries.h stream_sql).
#include <cctype>

#include <fmt/format.h>

#include "daemon/catalog/pg/pg_database.h"
#include "daemon/catalog/read_only_query.h"

namespace flarerig::pg {
namespace {

// On PostgreSQL: the connection is read-only (the server refuses a write), one statement only (libpq refuses
// more in one parameterised call), statement_timeout for the time limit.
// The first keyword of a statement, past comments and opening parentheses, lower-case.
std::string first_keyword(const std::string& sql) {
  size_t i = 0;
  for (;;) {
    while (i < sql.size() && (std::isspace(static_cast<unsigned char>(sql[i])) || sql[i] == '(')) ++i;
    if (sql.compare(i, 2, "--") == 0) {
      i = sql.find('\n', i);
      if (i == std::string::npos) return {};
    } else if (sql.compare(i, 2, "/*") == 0) {
      int depth = 0;  // PostgreSQL's block comments nest
      for (; i + 1 < sql.size(); ++i) {
        if (sql.compare(i, 2, "/*") == 0)
          ++depth, ++i;
        else if (sql.compare(i, 2, "*/") == 0 && --depth == 0)
          break;
      }
      i += 2;
    } else {
      break;
    }
  }
  std::string word;
  for (; i < sql.size() && std::isalpha(static_cast<unsigned char>(sql[i])); ++i)
    word.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(sql[i]))));
  return word;
}

}  // namespace

Status PostgresDatabase::stream_read_only(const std::string& sql, const SqlLimits& limits,
                                          const std::function<void(const std::vector<std::string>&)>& on_columns,
                                          const std::function<void(const std::vector<SqlValue>&)>& on_row) {
  DatabaseBackend& db = *this;
  // A query, nothing else: VACUUM (FULL), CLUSTER, REINDEX, LISTEN, COPY, SET, LOCK, DO, CALL ... are
  // refused here; writes inside a query are refused by the read-only transaction, other rigs' rows and
  // other backends by the reader role (rig_reader.h).
  if (const std::string k = first_keyword(sql); k != "select" && k != "with" && k != "values" && k != "table")
    return fail(
        ErrorCode::BadInput,
        fmt::format("{} is refused: {}", k.empty() ? std::string("this statement") : "'" + k + "'", kReadOnlyHint));
  if (auto s = db.exec(fmt::format("SET statement_timeout = {}", limits.time.count())); !s) return s;
  struct ResetTimeout {
    DatabaseBackend& db;
    ~ResetTimeout() { (void)db.exec("SET statement_timeout = 0"); }  // a lost connection resets it too
  } reset_timeout{db};
  auto prepared = db.prepare(sql);
  if (!prepared) return std::unexpected(prepared.error());
  Statement statement(std::move(*prepared));
  Statement* st = &statement;
  auto first = st->step();
  if (!first) {
    const std::string& msg = first.error().message;
    if (msg.find("statement timeout") != std::string::npos)
      return fail(ErrorCode::Timeout, fmt::format("the query ran longer than {} ms and was interrupted (--timeout-ms)",
                                                  limits.time.count()));
    if (msg.find("read-only transaction") != std::string::npos)
      return fail(ErrorCode::BadInput, std::string(kReadOnlyHint) + " (" + msg + ")");
    if (msg.find("permission denied") != std::string::npos)
      return fail(ErrorCode::BadInput,
                  "the rig's read-only role may not do that (it reads this rig's catalogue only): " + msg);
    if (msg.find("multiple commands") != std::string::npos)
      return fail(ErrorCode::BadInput, "one statement only: " + msg);
    return std::unexpected(first.error());
  }
  std::vector<std::string> columns;
  for (int c = 0; c < st->column_count(); ++c) columns.push_back(st->column_name(c));
  on_columns(columns);
  std::int64_t bytes = 0;
  std::vector<SqlValue> row(columns.size());
  for (bool more = *first; more;) {
    for (int c = 0; c < static_cast<int>(columns.size()); ++c) {
      row[c] = st->column_value(c);
      bytes += std::holds_alternative<std::string>(row[c])
                   ? static_cast<std::int64_t>(std::get<std::string>(row[c]).size())
                   : 8;
    }
    if (bytes > limits.max_bytes) return fail(ErrorCode::BadInput, result_too_large(limits.max_bytes));
    on_row(row);
    auto next = st->step();
    if (!next) return std::unexpected(next.error());
    more = *next;
  }
  return {};
}

}  // namespace flarerig::pg
