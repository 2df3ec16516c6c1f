#include "daemon/catalog/queries.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <functional>
#include <map>
#include <memory>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "daemon/catalog/query_terms.h"

namespace flarerig {
namespace {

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

// The pair rows, written once for both scopes. "@a=b@" marks a join term that a rig's own catalogue does
// not need and the shared one does (the same rig on both sides: "a.rig_uid = b.rig_uid AND ").
constexpr const char* kPairRows = R"SQL(
WITH p AS (
  SELECT @rig_columns@pr.id AS pair_id, s.id AS session_id, s.operator AS operator, sc.id AS scene_id, sc.idx + 1 AS scene,
         d.kind AS degradation, d.idx + 1 AS degradation_index, d.description AS degradation_note,
         cam.model AS camera_model, cam.serial AS camera_serial,
         g.id AS gt_capture_id, g.path AS gt_path, f.id AS flare_capture_id, f.path AS flare_path,
         f.captured_at AS captured_at, f.iso AS iso, f.shutter_s AS shutter_s, f.aperture_f AS aperture_f,
         pr.dx_px AS dx_px, pr.dy_px AS dy_px, pr.rotation_deg AS rotation_deg,
         pr.shift_px AS shift_px, pr.confidence AS confidence,
         pr.scene_change AS scene_change, pr.verdict AS verdict, pr.reason AS reason,
         (SELECT count(*) FROM light_source ls WHERE @ls=g@ls.capture_id = g.id) AS light_sources,
         g.sha256 AS gt_sha256, f.sha256 AS flare_sha256
  FROM pair pr
  @rig_join@JOIN capture f ON @f=pr@f.id = pr.flare_capture_id
  JOIN capture g ON @g=pr@g.id = pr.gt_capture_id
  JOIN scene sc ON @sc=f@sc.id = f.scene_id
  JOIN session s ON @s=sc@s.id = sc.session_id
  JOIN degradation d ON @d=f@d.id = f.degradation_id
  LEFT JOIN camera cam ON @cam=s@cam.id = s.camera_id
)
)SQL";

}  // namespace

std::string pair_rows_sql(PairScope scope) {
  const bool shared = scope == PairScope::AcrossRigs;
  std::string out;
  const std::string_view text = kPairRows;
  for (size_t i = 0; i < text.size();) {
    const size_t at = text.find('@', i);
    if (at == std::string_view::npos) {
      out.append(text.substr(i));
      break;
    }
    out.append(text.substr(i, at - i));
    const size_t end = text.find('@', at + 1);
    const std::string_view mark = text.substr(at + 1, end - at - 1);
    if (!shared) {
      // a rig's own catalogue: the mark stands for nothing
    } else if (mark == "rig_columns") {
      out += "pr.rig_uid::text AS rig_uid, rr.host AS rig_host, rr.root AS rig_root,\n         ";
    } else if (mark == "rig_join") {
      out += "JOIN rig_root rr ON rr.rig_uid = pr.rig_uid\n  ";
    } else {
      const size_t eq = mark.find('=');
      out += fmt::format("{}.rig_uid = {}.rig_uid AND ", mark.substr(0, eq), mark.substr(eq + 1));
    }
    i = end + 1;
  }
  return out;
}

namespace {

// Every pair of this catalogue, for filters to follow as " AND ...".
std::string one_rig_pairs() { return pair_rows_sql(PairScope::OneRig) + "SELECT * FROM p WHERE TRUE\n"; }

}  // namespace

nlohmann::json table_to_json(const Table& t) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : t.rows) {
    nlohmann::json o = nlohmann::json::object();
    for (size_t c = 0; c < t.columns.size(); ++c) o[t.columns[c]] = sql_value_to_json(r[c]);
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

nlohmann::json sql_value_to_json(const SqlValue& v) {
  return std::visit(
      [](const auto& x) -> nlohmann::json {
        if constexpr (std::is_same_v<std::decay_t<decltype(x)>, std::nullptr_t>)
          return nullptr;
        else
          return x;
      },
      v);
}

Result<std::string> pair_sort_column(const PairFilter& f) {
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
  return sort->second;
}

Result<Table> query_pairs(Catalog& catalog, const PairFilter& f) {
  auto sort = pair_sort_column(f);
  if (!sort) return std::unexpected(sort.error());
  // Only the filters that are set, each a constant fragment with a bound value (an "?N IS NULL OR ..."
  // form would keep SQLite from using the indexes). The ORDER BY column comes from the fixed map above.
  std::string sql = one_rig_pairs();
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
  sql += " ORDER BY " + *sort + (f.descending ? " DESC" : " ASC") + ", pair_id" +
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
      // Calibration runs (`catalog calibrations`) and sensor calibrations (the sensor_calibration table) are
      // sessions too, not capture sessions.
      " WHERE NOT EXISTS (SELECT 1 FROM calibration_run cr WHERE cr.session_id = s.id)"
      " AND NOT EXISTS (SELECT 1 FROM sensor_calibration sk WHERE sk.session_id = s.id) ORDER BY s.id");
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
  auto st = catalog.db().prepare(one_rig_pairs() + " AND pair_id = ?1");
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

Status stream_sql(Catalog& catalog, const std::string& sql, const SqlLimits& limits,
                  const std::function<void(const std::vector<std::string>&)>& on_columns,
                  const std::function<void(const std::vector<SqlValue>&)>& on_row) {
  return catalog.db().stream_read_only(sql, limits, on_columns, on_row);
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
