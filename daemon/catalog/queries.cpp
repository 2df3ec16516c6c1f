#include "daemon/catalog/queries.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <functional>
#include <map>
#include <memory>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sqlite3.h>

namespace flarerig {
namespace {

nlohmann::json to_json(const SqlValue& v) {
  return std::visit(
      [](const auto& x) -> nlohmann::json {
        if constexpr (std::is_same_v<std::decay_t<decltype(x)>, std::nullptr_t>)
          return nullptr;
        else
          return x;
      },
      v);
}

std::string to_text(const SqlValue& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::nullptr_t>)
          return "";
        else if constexpr (std::is_same_v<T, double>)
          return fmt::format("{:.6g}", x);
        else if constexpr (std::is_same_v<T, std::int64_t>)
          return std::to_string(x);
        else
          return x;
      },
      v);
}

Result<Table> collect(Statement& st) {
  Table t;
  for (int c = 0; c < st.column_count(); ++c) t.columns.push_back(st.column_name(c));
  for (;;) {
    auto row = st.step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    std::vector<SqlValue> r;
    for (int c = 0; c < st.column_count(); ++c) r.push_back(st.column_value(c));
    t.rows.push_back(std::move(r));
  }
  return t;
}

// One row per pair with everything a filter or a training loader wants.
constexpr const char* kPairs = R"SQL(
WITH p AS (
  SELECT pr.id AS pair_id, s.id AS session_id, s.operator AS operator, sc.id AS scene_id, sc.idx + 1 AS scene,
         d.kind AS degradation, d.idx + 1 AS degradation_index, d.description AS degradation_note,
         cam.model AS camera_model, cam.serial AS camera_serial,
         g.id AS gt_capture_id, g.path AS gt_path, f.id AS flare_capture_id, f.path AS flare_path,
         f.captured_at AS captured_at, f.iso AS iso, f.shutter_s AS shutter_s, f.aperture_f AS aperture_f,
         pr.dx_px AS dx_px, pr.dy_px AS dy_px, pr.rotation_deg AS rotation_deg,
         pr.shift_px AS shift_px, pr.confidence AS confidence,
         pr.scene_change AS scene_change, pr.verdict AS verdict, pr.reason AS reason,
         (SELECT count(*) FROM light_source ls WHERE ls.capture_id = g.id) AS light_sources,
         g.sha256 AS gt_sha256, f.sha256 AS flare_sha256
  FROM pair pr
  JOIN capture f ON f.id = pr.flare_capture_id
  JOIN capture g ON g.id = pr.gt_capture_id
  JOIN scene sc ON sc.id = f.scene_id
  JOIN session s ON s.id = sc.session_id
  JOIN degradation d ON d.id = f.degradation_id
  LEFT JOIN camera cam ON cam.id = s.camera_id
)
SELECT * FROM p WHERE TRUE
)SQL";

}  // namespace

nlohmann::json table_to_json(const Table& t) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : t.rows) {
    nlohmann::json o = nlohmann::json::object();
    for (size_t c = 0; c < t.columns.size(); ++c) o[t.columns[c]] = to_json(r[c]);
    out.push_back(std::move(o));
  }
  return out;
}

std::string table_to_csv(const Table& t) {
  auto field = [](const std::string& s) {
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  std::string out;
  for (size_t c = 0; c < t.columns.size(); ++c) out += (c ? "," : "") + field(t.columns[c]);
  out += "\n";
  for (const auto& r : t.rows) {
    for (size_t c = 0; c < r.size(); ++c) out += (c ? "," : "") + field(to_text(r[c]));
    out += "\n";
  }
  return out;
}

std::string table_to_text(const Table& t) {
  std::vector<size_t> w(t.columns.size());
  for (size_t c = 0; c < t.columns.size(); ++c) w[c] = t.columns[c].size();
  for (const auto& r : t.rows)
    for (size_t c = 0; c < r.size(); ++c) w[c] = std::min<size_t>(60, std::max(w[c], to_text(r[c]).size()));
  std::string out;
  auto line = [&](auto get) {
    for (size_t c = 0; c < t.columns.size(); ++c) {
      std::string s = get(c);
      if (s.size() > 60) s = s.substr(0, 57) + "...";
      out += s + std::string(w[c] - std::min(w[c], s.size()) + 2, ' ');
    }
    out += "\n";
  };
  line([&](size_t c) { return t.columns[c]; });
  for (const auto& r : t.rows) line([&](size_t c) { return to_text(r[c]); });
  out += fmt::format("({} row{})\n", t.rows.size(), t.rows.size() == 1 ? "" : "s");
  return out;
}

Result<Table> select_columns(const Table& t, const std::vector<std::string>& columns) {
  std::vector<size_t> picked;
  for (const auto& name : columns) {
    auto at = std::find(t.columns.begin(), t.columns.end(), name);
    if (at == t.columns.end())
      return fail(ErrorCode::BadInput,
                  fmt::format("no column '{}'; the columns are: {}", name, fmt::join(t.columns, ", ")));
    picked.push_back(static_cast<size_t>(at - t.columns.begin()));
  }
  Table out;
  for (size_t c : picked) out.columns.push_back(t.columns[c]);
  for (const auto& r : t.rows) {
    std::vector<SqlValue> row;
    for (size_t c : picked) row.push_back(r[c]);
    out.rows.push_back(std::move(row));
  }
  return out;
}

Result<Table> query_pairs(Catalog& catalog, const PairFilter& f) {
  static const std::map<std::string, std::string> kSort = {{"id", "pair_id"},
                                                           {"shift", "shift_px"},
                                                           {"confidence", "confidence"},
                                                           {"captured_at", "captured_at"},
                                                           {"light_sources", "light_sources"}};
  auto sort = kSort.find(f.sort);
  if (sort == kSort.end())
    return fail(ErrorCode::BadInput,
                "sort by id, shift, confidence, captured_at or light_sources, not '" + f.sort + "'");
  if (f.verdict != "accepted" && f.verdict != "rejected" && f.verdict != "all")
    return fail(ErrorCode::BadInput, "verdict is accepted, rejected or all, not '" + f.verdict + "'");
  // Only the filters that are set, each a constant fragment with a bound value (an "?N IS NULL OR ..."
  // form would keep SQLite from using the indexes). The ORDER BY column comes from the fixed map above.
  std::string sql = kPairs;
  std::vector<std::function<void(Statement&, int)>> binds;
  auto add = [&](const char* fragment, auto value) {
    sql += fragment;
    binds.push_back([value](Statement& st, int i) { st.bind(i, value); });
  };
  // Terms on columns with few distinct values or wide ranges carry a "+": they filter rows, but the index
  // walk follows the sort order (or a selective term: session, scene, dates), which ends after LIMIT.
  if (f.degradation) add(" AND +degradation = ?", *f.degradation);
  if (f.session) add(" AND session_id = ?", *f.session);
  if (f.scene) add(" AND scene_id = ?", *f.scene);
  if (f.operator_name) add(" AND operator = ?", *f.operator_name);
  if (f.camera) {
    add(" AND (camera_model = ?", *f.camera);
    add(" OR camera_serial = ?)", *f.camera);
  }
  if (f.since) add(" AND captured_at >= ?", *f.since);
  if (f.until) add(" AND captured_at < ?", *f.until);
  if (f.verdict != "all") add(" AND +verdict = ?", f.verdict);
  if (f.min_shift_px) add(" AND +shift_px >= ?", *f.min_shift_px);
  if (f.max_shift_px) add(" AND +shift_px <= ?", *f.max_shift_px);
  if (f.min_confidence) add(" AND +confidence >= ?", *f.min_confidence);
  if (f.min_light_sources) add(" AND light_sources >= ?", static_cast<std::int64_t>(*f.min_light_sources));
  if (f.max_light_sources) add(" AND light_sources <= ?", static_cast<std::int64_t>(*f.max_light_sources));
  sql += " ORDER BY " + sort->second + (f.descending ? " DESC" : " ASC") + ", pair_id" +
         (f.limit > 0 ? " LIMIT " + std::to_string(f.limit) : "");
  auto st = catalog.db().prepare(sql);
  if (!st) return std::unexpected(st.error());
  for (size_t i = 0; i < binds.size(); ++i) binds[i](*st, static_cast<int>(i + 1));
  return collect(*st);
}

Result<Table> query_sessions(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT s.id AS session_id, s.operator, s.status, s.started_at, s.ended_at, s.abort_reason, cam.model AS "
      "camera_model,"
      " (SELECT count(*) FROM scene sc WHERE sc.session_id = s.id) AS scenes,"
      " (SELECT count(*) FROM capture c JOIN scene sc ON sc.id = c.scene_id WHERE sc.session_id = s.id) AS captures,"
      " (SELECT count(*) FROM pair p JOIN capture c ON c.id = p.flare_capture_id JOIN scene sc ON sc.id = c.scene_id"
      "   WHERE sc.session_id = s.id AND p.verdict = 'accepted') AS pairs_accepted, s.notes"
      " FROM session s LEFT JOIN camera cam ON cam.id = s.camera_id"
      " WHERE NOT EXISTS (SELECT 1 FROM calibration_run cr WHERE cr.session_id = s.id) ORDER BY s.id");
  if (!st) return std::unexpected(st.error());
  return collect(*st);
}

Result<Table> query_scenes(Catalog& catalog, std::optional<RowId> session) {
  auto st = catalog.db().prepare(
      "SELECT sc.id AS scene_id, sc.session_id, sc.idx + 1 AS scene, sc.description,"
      " (SELECT count(*) FROM degradation d WHERE d.scene_id = sc.id) AS degradations,"
      " (SELECT count(*) FROM capture c WHERE c.scene_id = sc.id AND c.kind = 'gt') AS gt,"
      " (SELECT count(*) FROM capture c WHERE c.scene_id = sc.id AND c.kind = 'flare') AS flare"
      " FROM scene sc WHERE (?1 IS NULL OR sc.session_id = ?1) ORDER BY sc.id");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session);
  return collect(*st);
}

Result<Table> query_captures(Catalog& catalog, std::optional<std::string> kind, std::optional<RowId> session,
                             int limit) {
  auto st = catalog.db().prepare(
      "SELECT c.id AS capture_id, c.kind, c.status, c.path, c.width, c.height, c.iso, c.shutter_s, c.aperture_f, "
      "c.captured_at,"
      " c.take, d.kind AS degradation, sc.session_id, c.sha256"
      " FROM capture c LEFT JOIN scene sc ON sc.id = c.scene_id LEFT JOIN degradation d ON d.id = c.degradation_id"
      " WHERE (?1 IS NULL OR c.kind = ?1) AND (?2 IS NULL OR sc.session_id = ?2) ORDER BY c.id LIMIT ?3");
  if (!st) return std::unexpected(st.error());
  // No limit: the largest one (SQLite reads LIMIT -1 as none; PostgreSQL refuses a negative LIMIT).
  st->bind(1, kind)
      .bind(2, session)
      .bind(3, limit > 0 ? static_cast<std::int64_t>(limit) : std::numeric_limits<std::int64_t>::max());
  return collect(*st);
}

Result<nlohmann::json> show_capture(Catalog& catalog, RowId id) {
  auto st = catalog.db().prepare("SELECT * FROM capture WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, id);
  auto t = collect(*st);
  if (!t) return std::unexpected(t.error());
  if (t->rows.empty()) return fail(ErrorCode::NotFound, "no capture " + std::to_string(id));
  nlohmann::json j = table_to_json(*t)[0];
  auto ls = catalog.db().prepare(
      "SELECT idx, x_px, y_px, area_px, peak, saturated FROM light_source WHERE capture_id = ?1 ORDER BY idx");
  if (!ls) return std::unexpected(ls.error());
  ls->bind(1, id);
  auto lt = collect(*ls);
  if (!lt) return std::unexpected(lt.error());
  j["light_sources"] = table_to_json(*lt);
  auto pr = catalog.db().prepare(
      "SELECT id AS pair_id, gt_capture_id, flare_capture_id, verdict, reason FROM pair WHERE gt_capture_id = ?1 OR "
      "flare_capture_id = ?1");
  if (!pr) return std::unexpected(pr.error());
  pr->bind(1, id);
  auto pt = collect(*pr);
  if (!pt) return std::unexpected(pt.error());
  j["pairs"] = table_to_json(*pt);
  return j;
}

// The note of the smear a pair's flare shot was taken through. A degradation applied again after a regt
// (the glass re-cleaned for the new GT, then smeared again) keeps its catalogue row — the plan's
// degradation, its pairs counted together — whose description is the first smear's note; each
// application's own note is in the event log: the last 'confirmed' degrade event of the scene before the
// pair's 'shot' event. Empty: no such event, or an application confirmed without a note.
static Result<std::string> applied_note(Catalog& catalog, RowId session_id, RowId pair_id) {
  auto st = catalog.db().prepare(
      "SELECT kind, payload FROM event WHERE session_id = ?1 AND kind IN ('confirmed', 'shot') ORDER BY id");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id);
  std::map<int, std::string> last_note;  // scene -> the note of its latest degrade confirmation
  int scene_of_shot = 0;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    const auto payload = nlohmann::json::parse(st->column_text(1), nullptr, false);
    if (!payload.is_object()) continue;
    if (st->column_text(0) == "confirmed") {
      if (payload.value("phase", "") == "degrade") last_note[payload.value("scene", 0)] = payload.value("note", "");
      scene_of_shot = payload.value("scene", scene_of_shot);
    } else if (payload.contains("pair_id") && payload["pair_id"].is_number_integer() &&
               payload["pair_id"].get<RowId>() == pair_id) {
      return last_note.count(scene_of_shot) ? last_note[scene_of_shot] : std::string();
    }
  }
  return std::string();
}

Result<nlohmann::json> show_pair(Catalog& catalog, RowId id) {
  auto st = catalog.db().prepare(std::string(kPairs) + " AND pair_id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, id);
  auto t = collect(*st);
  if (!t) return std::unexpected(t.error());
  if (t->rows.empty()) return fail(ErrorCode::NotFound, "no pair " + std::to_string(id));
  nlohmann::json j = table_to_json(*t)[0];
  // The note of this pair's own smear (a re-applied degradation's, not the first application's).
  if (j["session_id"].is_number_integer()) {
    auto note = applied_note(catalog, j["session_id"].get<RowId>(), id);
    if (!note) return std::unexpected(note.error());
    if (!note->empty() && (!j["degradation_note"].is_string() || *note != j["degradation_note"].get<std::string>())) {
      j["degradation_first_note"] = j["degradation_note"];
      j["degradation_note"] = *note;
    }
  }
  auto gt = show_capture(catalog, j["gt_capture_id"].get<RowId>());
  auto fl = show_capture(catalog, j["flare_capture_id"].get<RowId>());
  if (gt) j["gt"] = *gt;
  if (fl) j["flare"] = *fl;
  return j;
}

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

std::string size_text(std::int64_t bytes) {
  constexpr std::int64_t kMb = 1024 * 1024;
  return bytes % kMb == 0 ? fmt::format("{} MB", bytes / kMb) : fmt::format("{} bytes", bytes);
}

const char* kReadOnlyHint =
    "`catalog sql` runs one read-only query (SELECT / WITH / VALUES) on the catalogue, which it opens read-only";

}  // namespace

// On PostgreSQL: the connection is read-only (the server refuses a write), one statement only (libpq refuses
// more in one parameterised call), statement_timeout for the time limit.
// The first keyword of a statement, past comments and opening parentheses, lower-case.
static std::string first_keyword(const std::string& sql) {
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

static Status stream_sql_postgres(Database& db, const std::string& sql, const SqlLimits& limits,
                                  const std::function<void(const std::vector<std::string>&)>& on_columns,
                                  const std::function<void(const std::vector<SqlValue>&)>& on_row) {
  // A query, nothing else: VACUUM (FULL), CLUSTER, REINDEX, LISTEN, COPY, SET, LOCK, DO, CALL ... are
  // refused here; writes inside a query are refused by the read-only transaction, other rigs' rows and
  // other backends by the reader role (rig_reader.h).
  if (const std::string k = first_keyword(sql); k != "select" && k != "with" && k != "values" && k != "table")
    return fail(
        ErrorCode::BadInput,
        fmt::format("{} is refused: {}", k.empty() ? std::string("this statement") : "'" + k + "'", kReadOnlyHint));
  if (auto s = db.exec(fmt::format("SET statement_timeout = {}", limits.time.count())); !s) return s;
  struct ResetTimeout {
    Database& db;
    ~ResetTimeout() { (void)db.exec("SET statement_timeout = 0"); }
  } reset_timeout{db};
  auto st = db.prepare(sql);
  if (!st) return std::unexpected(st.error());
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
    if (bytes > limits.max_bytes)
      return fail(ErrorCode::BadInput,
                  fmt::format("the result is larger than {} (--max-mb): narrow the query (WHERE, LIMIT) "
                              "or raise the cap; the rows before it were printed",
                              size_text(limits.max_bytes)));
    on_row(row);
    auto next = st->step();
    if (!next) return std::unexpected(next.error());
    more = *next;
  }
  return {};
}

Status stream_sql(Catalog& catalog, const std::string& sql, const SqlLimits& limits,
                  const std::function<void(const std::vector<std::string>&)>& on_columns,
                  const std::function<void(const std::vector<SqlValue>&)>& on_row) {
  if (catalog.db().engine() == Database::Engine::Postgres)
    return stream_sql_postgres(catalog.db(), sql, limits, on_columns, on_row);
  sqlite3* db = catalog.db().handle();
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
      if (bytes > limits.max_bytes)
        return fail(ErrorCode::BadInput,
                    fmt::format("the result is larger than {} (--max-mb): narrow the query (WHERE, LIMIT) "
                                "or raise the cap; the rows before it were printed",
                                size_text(limits.max_bytes)));
    }
    on_row(row);
    if (Clock::now() > deadline) return timeout();
  }
}

Result<Table> run_sql(Catalog& catalog, const std::string& sql, const SqlLimits& limits) {
  Table t;
  auto s = stream_sql(
      catalog, sql, limits, [&](const std::vector<std::string>& c) { t.columns = c; },
      [&](const std::vector<SqlValue>& r) { t.rows.push_back(r); });
  if (!s) return std::unexpected(s.error());
  return t;
}

Result<Table> run_sql(Catalog& catalog, const std::string& sql, std::chrono::milliseconds limit) {
  SqlLimits l;
  l.time = limit;
  return run_sql(catalog, sql, l);
}

}  // namespace flarerig
