// One table at a time, parents before children, each batch a JSON array that PostgreSQL unpacks with
// json_populate_recordset: one statement per batch, values never spliced into SQL text.
#include "daemon/catalog/pg/shared_sync.h"

#include <algorithm>
#include <chrono>
#include <optional>
#include <set>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/query_terms.h"

namespace flarerig::shared {
namespace {

struct TableSpec {
  const char* name;
  const char* key;       // integer key the batches and the resume mark follow
  const char* columns;   // the same in SQLite and PostgreSQL (rig_uid is added on the shared side)
  const char* conflict;  // the row's local key, after rig_uid
  bool incremental;      // rows never change once written: resume from the mark, ON CONFLICT DO NOTHING
};

// Parents before children. The tables SQLite updates in place are small and re-sent in full every sync.
constexpr TableSpec kTables[] = {
    {"rig", "id", "id, name, notes", "id", false},
    {"camera", "id", "id, model, serial", "id", true},
    {"lens", "id", "id, model, serial", "id", true},
    {"session", "id",
     "id, rig_id, camera_id, lens_id, operator, notes, plan_json, status, abort_reason, started_at, ended_at", "id",
     false},
    {"scene", "id", "id, session_id, idx, description", "id", true},
    {"degradation", "id", "id, scene_id, idx, kind, description, applied_at", "id", true},
    {"capture", "id",
     "id, scene_id, degradation_id, kind, seq, path, sha256, bytes, width, height, iso, shutter_s, aperture_f, "
     "focal_length_mm,"
     " white_balance, camera_serial, captured_at, status, take",
     "id", true},
    {"light_source", "capture_id", "capture_id, idx, x_px, y_px, area_px, peak, saturated", "capture_id, idx", true},
    {"pair", "id",
     "id, gt_capture_id, flare_capture_id, dx_px, dy_px, rotation_deg, confidence, scene_change, settings_match, "
     "verdict, reason, checked_at",
     "id", true},
    {"event", "id", "id, at, session_id, kind, payload", "id", true},
    {"session_progress", "session_id", "session_id, state, cursor_json, updated_at", "session_id", false},
    {"calibration_run", "id",
     "id, session_id, lens_state, plan_json, state, cursor_json, homography_json, homography_rms_px, summary_json, "
     "report_dir, updated_at",
     "id", false},
    {"calibration_point", "id",
     "id, run_id, idx, plate_x_mm, plate_y_mm, x_px, y_px, ok, truncated, clipped, log_ncc, spectrum_ncc, ee50_px, "
     "ee80_px, ee95_px,"
     " ee80_ratio, streak_deg, streak_coherence, reason",
     "id", false},
    {"calibration_frame", "capture_id", "capture_id, point_id, exposure_idx", "capture_id", true},
    {"ghost_analysis", "capture_id",
     "capture_id, mode, pair_id, centre_constraint, centre_x_px, centre_y_px, centrosymmetry, rms_line_distance_px, "
     "light_sources,"
     " candidates, ghosts, note, analysed_at",
     "capture_id", false},
    {"ghost", "capture_id",
     "capture_id, idx, x_px, y_px, radius_px, energy, source_idx, source_x_px, source_y_px, k, line_distance_px",
     "capture_id, idx", false},
    {"view_sequence", "id",
     "id, session_id, scene_id, views, step_mm, slider, reference_capture_id, plan_json, state, cursor_json, "
     "updated_at",
     "id", false},
    {"view_capture", "capture_id", "capture_id, sequence_id, view_idx, take, slider_mm, sharpness, accepted",
     "capture_id", false},
    // After view_capture: the shared trigger checks the reference is an accepted view of the sequence.
    {"reflective_pair", "id",
     "id, sequence_id, reference_capture_id, view_idx, fused_path, fused_sha256, support_path, support_sha256, "
     "report_path, report_sha256,"
     " views_fused, estimator, mean_support, unsupported_pixels, centre_x_px, centre_y_px, created_at",
     "id", true},
    {"sensor_calibration", "id",
     "id, session_id, camera_id, iso, shutter_s, aperture_f, plan_json, state, cursor_json, black_level, read_noise, "
     "gain_e_per_unit, e_per_dn, read_noise_e, luminance_read_variance, luminance_gain, hot_pixels_json, ptc_json, "
     "updated_at",
     "id", false},
    {"sensor_frame", "capture_id", "capture_id, calibration_id, kind, idx", "capture_id", true},
};

std::vector<std::string> split_columns(const char* list) {
  std::vector<std::string> out;
  std::string cur;
  for (const char* p = list;; ++p) {
    if (*p == ',' || *p == '\0') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
      if (!*p) break;
    } else if (*p != ' ') {
      cur += *p;
    }
  }
  return out;
}

std::string quoted_list(const std::vector<std::string>& cols, const char* prefix = "") {
  std::string out;
  for (const auto& c : cols) out += fmt::format("{}{}\"{}\"", out.empty() ? "" : ", ", prefix, c);
  return out;
}

// Built from the constant table list above only.
std::string upsert_sql(const TableSpec& t) {
  const auto cols = split_columns(t.columns);
  const auto keys = split_columns(t.conflict);
  std::string sql = fmt::format(
      "INSERT INTO \"{0}\" AS t (rig_uid, {1}) SELECT $1::uuid, {1} FROM json_populate_recordset(NULL::\"{0}\", "
      "$2::json)"
      " ON CONFLICT (rig_uid, {2}) ",
      t.name, quoted_list(cols), quoted_list(keys));
  if (t.incremental) return sql + "DO NOTHING";
  std::vector<std::string> changing;
  for (const auto& c : cols)
    if (std::find(keys.begin(), keys.end(), c) == keys.end()) changing.push_back(c);
  std::string set;
  for (const auto& c : changing) set += fmt::format("{}\"{}\" = EXCLUDED.\"{}\"", set.empty() ? "" : ", ", c, c);
  return sql + fmt::format("DO UPDATE SET {} WHERE ({}) IS DISTINCT FROM ({})", set, quoted_list(changing, "t."),
                           quoted_list(changing, "EXCLUDED."));
}

Result<std::int64_t> local_int(Database& db, const std::string& sql, std::int64_t bound) {
  auto st = db.prepare(sql);
  if (!st) return std::unexpected(st.error());
  st->bind(1, bound);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  return *row ? st->column_int(0) : 0;
}

Result<nlohmann::json> local_rows(Database& db, const TableSpec& t, std::int64_t lo, std::int64_t hi) {
  auto st = db.prepare(
      fmt::format("SELECT {} FROM {} WHERE {} > ?1 AND {} <= ?2 ORDER BY {}", t.columns, t.name, t.key, t.key, t.key));
  if (!st) return std::unexpected(st.error());
  st->bind(1, lo).bind(2, hi);
  nlohmann::json rows = nlohmann::json::array();
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    nlohmann::json o = nlohmann::json::object();
    for (int c = 0; c < st->column_count(); ++c) o[st->column_name(c)] = sql_value_to_json(st->column_value(c));
    rows.push_back(std::move(o));
  }
  return rows;
}

// The SQLite read transaction every table of one sync is read in (rolled back: nothing is written).
class ReadSnapshot {
 public:
  explicit ReadSnapshot(Database& db) : db_(db) {}
  Status begin() {
    if (auto s = db_.exec("BEGIN"); !s) return s;
    open_ = true;
    if (auto n = db_.query_int("SELECT count(*) FROM rig_identity"); !n) return std::unexpected(n.error());
    return {};
  }
  ~ReadSnapshot() {
    if (open_) (void)db_.exec("ROLLBACK");  // a read snapshot: nothing of it to keep or report
  }

 private:
  Database& db_;
  bool open_ = false;
};

// Held for the whole sync on the session: two syncs of one rig at once would race on its resume marks.
constexpr int kRigLockSpace = 0x464C5247;

Status check_and_record_root(SharedCatalog& shared, const SyncReport& r, bool moved) {
  std::optional<std::pair<std::string, std::string>> prev;
  auto p = shared.query("reading the rig", "SELECT host, root FROM rig_root WHERE rig_uid = $1::uuid", {r.rig_uid});
  if (!p) return std::unexpected(p.error());
  if (!p->empty()) prev.emplace(p->text(0, 0), p->text(0, 1));
  if (prev && !moved && (prev->first != r.host || prev->second != r.root))
    return fail(ErrorCode::BadInput,
                fmt::format("rig {} was synced from {}:{} and this is {}:{}. If the dataset moved, sync again with "
                            "--moved; if it is a copy of "
                            "that dataset root, it carries that rig's identity and must not be synced as a second rig",
                            r.rig_uid, prev->first, prev->second, r.host, r.root));
  auto recorded =
      shared.query("recording the rig",
                   "INSERT INTO rig_root(rig_uid, host, root) VALUES ($1::uuid, $2, $3) ON CONFLICT (rig_uid) DO UPDATE"
                   " SET host = EXCLUDED.host, root = EXCLUDED.root, last_synced_at = now()",
                   {r.rig_uid, r.host, r.root});
  if (!recorded) return std::unexpected(recorded.error());
  return {};
}

// Capture rows change in one way after they are written: their status (ok / rejected / missing).
Result<TableSync> sync_capture_status(Database& db, SharedCatalog& shared, const std::string& uid) {
  std::map<std::int64_t, std::string> local;
  {
    auto st = db.prepare("SELECT id, status FROM capture WHERE status <> 'ok'");
    if (!st) return std::unexpected(st.error());
    for (;;) {
      auto row = st->step();
      if (!row) return std::unexpected(row.error());
      if (!*row) break;
      local[st->column_int(0)] = st->column_text(1);
    }
  }
  TableSync out;
  auto s = shared.in_transaction("syncing capture status", [&](SharedTransaction& tx) -> Status {
    nlohmann::json changes = nlohmann::json::array();
    auto remote = tx.exec("SELECT id, status FROM capture WHERE rig_uid = $1::uuid AND status <> 'ok'", {uid});
    if (!remote) return std::unexpected(remote.error());
    for (size_t i = 0; i < remote->rows.size(); ++i)
      if (const auto id = remote->integer(i, 0); !local.count(id)) changes.push_back({{"id", id}, {"status", "ok"}});
    for (const auto& [id, status] : local) changes.push_back({{"id", id}, {"status", status}});
    out.sent = static_cast<std::int64_t>(changes.size());
    if (changes.empty()) return {};
    auto r = tx.exec(
        "UPDATE capture c SET status = j.status FROM json_to_recordset($2::json) AS j(id BIGINT, status TEXT)"
        " WHERE c.rig_uid = $1::uuid AND c.id = j.id AND c.status IS DISTINCT FROM j.status",
        {uid, changes.dump()});
    if (!r) return std::unexpected(r.error());
    out.written = r->affected;
    return {};
  });
  if (!s) return std::unexpected(s.error());
  return out;
}

Result<TableSync> sync_table(Database& db, SharedCatalog& shared, const std::string& uid, const TableSpec& t, int batch,
                             const SyncProgress& progress) {
  std::int64_t mark = 0;
  if (t.incremental) {
    auto r = shared.query("reading the resume mark",
                          "SELECT last_key FROM sync_state WHERE rig_uid = $1::uuid AND table_name = $2",
                          {uid, std::string(t.name)});
    if (!r) return std::unexpected(r.error());
    if (!r->empty()) mark = r->integer(0, 0);
  }
  auto top = db.query_int(fmt::format("SELECT coalesce(max({}), 0) FROM {}", t.key, t.name));
  if (!top) return std::unexpected(top.error());
  if (mark > *top)
    return fail(
        ErrorCode::BadInput,
        fmt::format("the shared catalogue holds {} rows of this rig up to {} {}, but this catalogue ends at {}: "
                    "it is not the catalogue that was synced (a restored backup?)",
                    t.name, t.key, mark, *top));
  auto total = local_int(db, fmt::format("SELECT count(*) FROM {} WHERE {} > ?1", t.name, t.key), mark);
  if (!total) return std::unexpected(total.error());
  const std::string sql = upsert_sql(t);
  TableSync out;
  for (std::int64_t lo = mark; lo < *top;) {
    const std::int64_t hi = std::min<std::int64_t>(lo + batch, *top);
    auto rows = local_rows(db, t, lo, hi);
    if (!rows) return std::unexpected(rows.error());
    const auto n = static_cast<std::int64_t>(rows->size());
    auto s = shared.in_transaction(fmt::format("syncing {}", t.name), [&](SharedTransaction& tx) -> Status {
      if (n > 0) {
        auto w = tx.exec(sql, {uid, rows->dump()});
        if (!w) return std::unexpected(w.error());
        out.written += w->affected;
      }
      if (t.incremental) {
        auto m = tx.exec(
            "INSERT INTO sync_state(rig_uid, table_name, last_key) VALUES ($1::uuid, $2, $3)"
            " ON CONFLICT (rig_uid, table_name) DO UPDATE SET last_key = EXCLUDED.last_key",
            {uid, std::string(t.name), pg::param(hi)});
        if (!m) return std::unexpected(m.error());
      }
      return {};
    });
    if (!s) return std::unexpected(s.error());
    out.sent += n;
    lo = hi;
    if (progress) progress(t.name, out.sent, *total);
  }
  return out;
}

}  // namespace

Result<SyncReport> sync_catalog(Catalog& local, SharedCatalog& shared, const SyncOptions& options,
                                const SyncProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.batch_keys < 1) return fail(ErrorCode::BadInput, "the batch size is at least 1");
  SyncReport report;
  auto uid = rig_uid(local);
  if (!uid) return std::unexpected(uid.error());
  report.rig_uid = *uid;
  report.host = this_host();
  std::error_code ec;
  report.root = std::filesystem::weakly_canonical(std::filesystem::absolute(local.root()), ec).string();
  if (ec) report.root = std::filesystem::absolute(local.root()).string();

  auto lock = shared.query("locking the rig", "SELECT pg_try_advisory_lock($1, hashtext($2))",
                           {pg::param(kRigLockSpace), *uid});
  if (!lock) return std::unexpected(lock.error());
  if (!lock->boolean(0, 0))
    return fail(ErrorCode::Busy, "another sync of rig " + *uid + " into this shared catalogue is running", true);
  // The lock is the server session's: a reconnect (a lost COMMIT reply, a server restart) drops it, and
  // every later transaction of this sync then fails instead of going on unlocked.
  shared.pin_session();
  struct Unlock {
    SharedCatalog& shared;
    const std::string& uid;
    ~Unlock() {
      const std::string sql = "SELECT pg_advisory_unlock($1, hashtext($2))";
      (void)shared.query("unlocking", sql, {pg::param(kRigLockSpace), uid});  // fails only if lost: lock gone too
      shared.unpin_session();
    }
  } unlock{shared, *uid};

  if (auto s = check_and_record_root(shared, report, options.moved); !s) return std::unexpected(s.error());
  ReadSnapshot snapshot(local.db());
  if (auto s = snapshot.begin(); !s) return std::unexpected(s.error());
  for (const auto& t : kTables) {
    auto r = sync_table(local.db(), shared, *uid, t, options.batch_keys, progress);
    if (!r) return std::unexpected(r.error());
    report.tables[t.name] = *r;
    if (std::string_view(t.name) == "capture") {
      auto st = sync_capture_status(local.db(), shared, *uid);
      if (!st) return std::unexpected(st.error());
      report.tables["capture_status"] = *st;
    }
  }
  for (const auto& [_, t] : report.tables) {
    report.rows_sent += t.sent;
    report.rows_written += t.written;
  }
  report.captures_written = report.tables["capture"].written;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace flarerig::shared
