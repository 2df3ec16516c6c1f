// `catalog sql` on SQLite: an authorizer that lets a statement only read, a guarded printf(), the length
// limit and a progress handler for the time limit (the contract: queries.h stream_sql).
#include <chrono>
#include <cstring>
#include <map>

#include <fmt/format.h>

#include "daemon/catalog/read_only_query.h"
#include "daemon/catalog/sqlite_database.h"

namespace flarerig {
namespace {

// The authorizer of `catalog sql`: reading only. Everything else (ATTACH / DETACH, PRAGMA, transactions,
// INSERT / UPDATE / DELETE, CREATE / DROP / ALTER, ANALYZE, REINDEX, savepoints) is denied at prepare.
int read_only_authorizer(void* denied, int action, const char* a, const char* b, const char*, const char*) {
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_RECURSIVE:
      return SQLITE_OK;
    case SQLITE_FUNCTION:
      // fts3_tokenizer('porter') hands out a pointer into the process (and, with an argument, takes one).
      if (b && (sqlite3_stricmp(b, "fts3_tokenizer") == 0 || sqlite3_stricmp(b, "load_extension") == 0)) {
        auto* what = static_cast<std::string*>(denied);
        if (what->empty()) *what = fmt::format("the function {}()", b);
        return SQLITE_DENY;
      }
      return SQLITE_OK;
    default:
      break;
  }
  auto* what = static_cast<std::string*>(denied);
  if (what->empty()) {
    switch (action) {
      case SQLITE_ATTACH:
        *what = fmt::format("ATTACH '{}'", a ? a : "");
        break;
      case SQLITE_DETACH:
        *what = "DETACH";
        break;
      case SQLITE_PRAGMA:
        *what = fmt::format("PRAGMA {}", a ? a : "");
        break;
      case SQLITE_TRANSACTION:
      case SQLITE_SAVEPOINT:
        *what = "a transaction statement";
        break;
      default:
        *what = "a statement that changes the database";
        break;
    }
  }
  return SQLITE_DENY;
}

std::string hex_blob(const void* data, int n) {
  static const char* digits = "0123456789abcdef";
  std::string out = "X'";
  out.reserve(static_cast<size_t>(n) * 2 + 3);
  const auto* p = static_cast<const unsigned char*>(data);
  for (int i = 0; i < n; ++i) {
    out.push_back(digits[p[i] >> 4]);
    out.push_back(digits[p[i] & 15]);
  }
  out.push_back('\'');
  return out;
}

// SQLite 3.40's printf() appends a `%.*c` field one character at a time and checks neither the length
// limit nor the progress handler while it does: printf('%.*c', 2e9, 'x') ran 7.4 s against a 5 s limit.
// Under `catalog sql`, printf() and format() check every width and precision first and then format on a
// side connection of their own (the built-in function, which the override hides on this one).
constexpr std::int64_t kMaxPrintfField = 1'000'000;

bool printf_fields_fit(sqlite3_value** argv, int argc) {
  const auto* f = reinterpret_cast<const char*>(sqlite3_value_text(argv[0]));
  if (!f) return true;
  int next = 1;
  auto field = [&](const char*& p) {
    if (*p == '*') {
      ++p;
      const std::int64_t v = next < argc ? sqlite3_value_int64(argv[next]) : 0;
      ++next;
      return v >= -kMaxPrintfField && v <= kMaxPrintfField;
    }
    std::int64_t v = 0;
    for (; *p >= '0' && *p <= '9'; ++p)
      if ((v = v * 10 + (*p - '0')) > kMaxPrintfField) return false;
    return true;
  };
  for (const char* p = f; *p; ++p) {
    if (*p != '%') continue;
    if (*++p == '%') continue;
    while (*p && std::strchr("-+ 0#,!", *p)) ++p;
    if (!field(p)) return false;
    if (*p == '.' && !field(++p)) return false;
    while (*p == 'l') ++p;
    if (!*p) break;
    ++next;  // the conversion's own argument
  }
  return true;
}

struct PrintfGuard {
  sqlite3* side = nullptr;
  std::map<int, sqlite3_stmt*> statements;  // by argument count
  std::int64_t max_length = 0;
  ~PrintfGuard() {
    for (auto& [n, st] : statements) sqlite3_finalize(st);
    if (side) sqlite3_close(side);
  }
};

void guarded_printf(sqlite3_context* ctx, int argc, sqlite3_value** argv) {
  auto* g = static_cast<PrintfGuard*>(sqlite3_user_data(ctx));
  if (argc == 0) return sqlite3_result_null(ctx);
  if (!printf_fields_fit(argv, argc))
    return sqlite3_result_error(
        ctx,
        fmt::format("printf(): a width or precision above {} is refused in `catalog sql`", kMaxPrintfField).c_str(),
        -1);
  if (!g->side) {
    if (sqlite3_open_v2(":memory:", &g->side, SQLITE_OPEN_READWRITE | SQLITE_OPEN_MEMORY, nullptr) != SQLITE_OK)
      return sqlite3_result_error_nomem(ctx);
    sqlite3_limit(g->side, SQLITE_LIMIT_LENGTH, static_cast<int>(g->max_length));
  }
  sqlite3_stmt*& st = g->statements[argc];
  if (!st) {
    std::string sql = "SELECT printf(?";
    for (int i = 1; i < argc; ++i) sql += ",?";
    sql += ")";
    if (sqlite3_prepare_v2(g->side, sql.c_str(), -1, &st, nullptr) != SQLITE_OK)
      return sqlite3_result_error(ctx, sqlite3_errmsg(g->side), -1);
  }
  sqlite3_reset(st);
  for (int i = 0; i < argc; ++i) sqlite3_bind_value(st, i + 1, argv[i]);
  const int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW) return sqlite3_result_value(ctx, sqlite3_column_value(st, 0));
  if (rc == SQLITE_TOOBIG) return sqlite3_result_error_toobig(ctx);
  sqlite3_result_error(ctx, sqlite3_errmsg(g->side), -1);
}

}  // namespace

Status SqliteDatabase::stream_read_only(const std::string& sql, const SqlLimits& limits,
                                        const std::function<void(const std::vector<std::string>&)>& on_columns,
                                        const std::function<void(const std::vector<SqlValue>&)>& on_row) {
  sqlite3* db = db_;
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + limits.time;
  const auto timeout = [&] {
    return fail(ErrorCode::Timeout,
                fmt::format("the query ran longer than {} ms and was interrupted (--timeout-ms); output included",
                            limits.time.count()));
  };
  const int old_length =
      sqlite3_limit(db, SQLITE_LIMIT_LENGTH, static_cast<int>(std::min<std::int64_t>(limits.max_bytes, 1'000'000'000)));
  std::string denied;
  sqlite3_set_authorizer(db, read_only_authorizer, &denied);
  PrintfGuard printf_guard;
  printf_guard.max_length = std::min<std::int64_t>(limits.max_bytes, 1'000'000'000);
  for (const char* name : {"printf", "format"})
    sqlite3_create_function(db, name, -1, SQLITE_UTF8 | SQLITE_DETERMINISTIC, &printf_guard, guarded_printf, nullptr,
                            nullptr);
  sqlite3_progress_handler(
      db, 10000, [](void* p) -> int { return Clock::now() > *static_cast<const Clock::time_point*>(p) ? 1 : 0; },
      const_cast<Clock::time_point*>(&deadline));
  struct Restore {
    sqlite3* db;
    int length;
    ~Restore() {
      for (const char* name : {"printf", "format"})
        sqlite3_create_function(db, name, -1, SQLITE_UTF8 | SQLITE_DETERMINISTIC, nullptr, nullptr, nullptr, nullptr);
      sqlite3_progress_handler(db, 0, nullptr, nullptr);
      sqlite3_set_authorizer(db, nullptr, nullptr);
      sqlite3_limit(db, SQLITE_LIMIT_LENGTH, length);
    }
  } restore{db, old_length};

  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> st(raw, sqlite3_finalize);
  if (rc != SQLITE_OK) {
    if (!denied.empty()) return fail(ErrorCode::BadInput, fmt::format("{} is refused: {}", denied, kReadOnlyHint));
    return fail(ErrorCode::BadInput, std::string("SQL error: ") + sqlite3_errmsg(db));
  }
  if (!st) return fail(ErrorCode::BadInput, "empty SQL statement");
  // Text after the first statement: refused unless it is only whitespace, semicolons and comments.
  if (tail && *tail) {
    sqlite3_stmt* next = nullptr;
    const int rc2 = sqlite3_prepare_v2(db, tail, -1, &next, nullptr);
    sqlite3_finalize(next);
    if (rc2 != SQLITE_OK || next)
      return fail(ErrorCode::BadInput,
                  fmt::format("one statement only: the text after the first ';' ({}) would be ignored, so nothing ran",
                              std::string(tail).substr(0, 60)));
  }
  if (!sqlite3_stmt_readonly(st.get()))  // VACUUM [INTO] passes the authorizer (it has no action code)
    return fail(ErrorCode::BadInput, std::string("this statement is refused (it writes): ") + kReadOnlyHint);

  std::vector<std::string> columns;
  const int ncol = sqlite3_column_count(st.get());
  for (int c = 0; c < ncol; ++c) columns.emplace_back(sqlite3_column_name(st.get(), c));
  on_columns(columns);
  std::int64_t bytes = 0;
  std::vector<SqlValue> row(static_cast<size_t>(ncol));
  for (;;) {
    const int s = sqlite3_step(st.get());
    if (s == SQLITE_DONE) return {};
    if (s != SQLITE_ROW) {
      if (Clock::now() > deadline || s == SQLITE_INTERRUPT) return timeout();
      if (s == SQLITE_TOOBIG)
        return fail(ErrorCode::BadInput, fmt::format("a value is larger than {} (--max-mb): {}",
                                                     size_text(limits.max_bytes), sqlite3_errmsg(db)));
      const std::string msg = sqlite3_errmsg(db);
      if (msg.find("readonly") != std::string::npos)
        return fail(ErrorCode::BadInput, std::string(kReadOnlyHint) + " (" + msg + ")");
      if (msg.find("is refused in `catalog sql`") != std::string::npos) return fail(ErrorCode::BadInput, msg);
      return fail(ErrorCode::Internal, "SQL error: " + msg);
    }
    for (int c = 0; c < ncol; ++c) {
      switch (sqlite3_column_type(st.get(), c)) {
        case SQLITE_INTEGER:
          row[c] = static_cast<std::int64_t>(sqlite3_column_int64(st.get(), c));
          bytes += 8;
          break;
        case SQLITE_FLOAT:
          row[c] = sqlite3_column_double(st.get(), c);
          bytes += 8;
          break;
        case SQLITE_NULL:
          row[c] = nullptr;
          break;
        case SQLITE_BLOB: {
          const void* data = sqlite3_column_blob(st.get(), c);
          const int n = sqlite3_column_bytes(st.get(), c);
          bytes += 2 * static_cast<std::int64_t>(n) + 3;
          if (bytes > limits.max_bytes) break;
          row[c] = hex_blob(data, n);
          break;
        }
        default: {
          const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(st.get(), c));
          const int n = sqlite3_column_bytes(st.get(), c);
          bytes += n;
          if (bytes > limits.max_bytes) break;
          row[c] = std::string(text ? text : "", static_cast<size_t>(n));
        }
      }
      if (bytes > limits.max_bytes) return fail(ErrorCode::BadInput, result_too_large(limits.max_bytes));
    }
    on_row(row);
    if (Clock::now() > deadline) return timeout();
  }
}

}  // namespace flarerig
