// Catalogue inserts and the queries the demo and `catalog stats` need.
#include "daemon/catalog/catalog.h"

#include <chrono>
#include <fmt/chrono.h>
#include <fmt/format.h>

#include "daemon/catalog/migrations.h"

namespace flarerig {

std::string utc_now_iso8601() {
  auto now = std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());
  return fmt::format("{:%FT%T}Z", now);
}

Result<Catalog> Catalog::open(const std::filesystem::path& root) {
  std::error_code ec;
  std::filesystem::create_directories(root, ec);
  if (ec) return fail(ErrorCode::Io, "cannot create dataset root " + root.string() + ": " + ec.message());
  auto db = Database::open(root / kFileName);
  if (!db) return std::unexpected(db.error());
  if (auto s = migrate(*db); !s) return std::unexpected(s.error());
  return Catalog(std::move(*db), root);
}

Result<Catalog> Catalog::open_read_only(const std::filesystem::path& root) {
  if (!std::filesystem::exists(root / kFileName))
    return fail(ErrorCode::NotFound, "no catalogue at " + (root / kFileName).string());
  auto db = Database::open(root / kFileName, Database::Mode::ReadOnly);
  if (!db) return std::unexpected(db.error());
  auto app = db->query_int("PRAGMA application_id");
  if (!app) return std::unexpected(app.error());
  if (*app != kCatalogApplicationId)
    return fail(ErrorCode::BadInput, (root / kFileName).string() + " is not a flarerig catalogue");
  // A read-only open cannot migrate: an older catalogue gets told how to upgrade, a newer one is refused.
  auto version = db->query_int("PRAGMA user_version");
  if (!version) return std::unexpected(version.error());
  const std::int64_t latest = embedded_migrations().back().version;
  if (*version < latest)
    return fail(ErrorCode::BadInput,
                fmt::format("{} has schema version {}, this flarerig reads version {}: upgrade it once with "
                            "`flarerig catalog migrate --root {}` (starting flarerigd on it does the same)",
                            (root / kFileName).string(), *version, latest, root.string()));
  if (*version > latest)
    return fail(ErrorCode::BadInput,
                fmt::format("{} has schema version {}, newer than this flarerig ({}): use a newer flarerig",
                            (root / kFileName).string(), *version, latest));
  return Catalog(std::move(*db), root);
}

namespace {

Result<RowId> insert_returning_id(Database& db, Statement& st) {
  if (auto s = st.run(); !s) return std::unexpected(s.error());
  return db.last_insert_id();
}

Result<RowId> ensure_named(Database& db, std::string_view insert_sql, std::string_view select_sql, const std::string& a,
                           const std::string& b) {
  auto ins = db.prepare(insert_sql);
  if (!ins) return std::unexpected(ins.error());
  ins->bind(1, a).bind(2, b);
  if (auto s = ins->run(); !s) return std::unexpected(s.error());
  auto sel = db.prepare(select_sql);
  if (!sel) return std::unexpected(sel.error());
  sel->bind(1, a).bind(2, b);
  auto row = sel->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::Internal, "row vanished after insert");
  return sel->column_int(0);
}

}  // namespace

Result<RowId> Catalog::ensure_camera(const std::string& model, const std::string& serial) {
  return ensure_named(db_, "INSERT OR IGNORE INTO camera(model, serial) VALUES (?1, ?2)",
                      "SELECT id FROM camera WHERE model = ?1 AND serial = ?2", model, serial);
}

Result<RowId> Catalog::ensure_lens(const std::string& model, const std::string& serial) {
  return ensure_named(db_, "INSERT OR IGNORE INTO lens(model, serial) VALUES (?1, ?2)",
                      "SELECT id FROM lens WHERE model = ?1 AND serial = ?2", model, serial);
}

Result<RowId> Catalog::create_session(const std::string& operator_name, const std::string& notes,
                                      const std::string& plan_json, std::optional<RowId> camera_id,
                                      std::optional<RowId> lens_id) {
  auto st = db_.prepare(
      "INSERT INTO session(operator, notes, plan_json, camera_id, lens_id, started_at) VALUES (?1, ?2, ?3, ?4, ?5, "
      "?6)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, operator_name)
      .bind(2, notes)
      .bind(3, plan_json)
      .bind(4, camera_id)
      .bind(5, lens_id)
      .bind(6, utc_now_iso8601());
  return insert_returning_id(db_, *st);
}

Status Catalog::end_session(RowId session_id, const std::string& status, const std::string& reason) {
  auto st = db_.prepare("UPDATE session SET status = ?2, abort_reason = ?3, ended_at = ?4 WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id).bind(2, status).bind(3, reason).bind(4, utc_now_iso8601());
  return st->run();
}

Result<RowId> Catalog::add_scene(RowId session_id, int idx, const std::string& description) {
  auto st = db_.prepare_cached("INSERT INTO scene(session_id, idx, description) VALUES (?1, ?2, ?3)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id).bind(2, idx).bind(3, description);
  return insert_returning_id(db_, *st);
}

Result<RowId> Catalog::add_degradation(RowId scene_id, int idx, const std::string& kind,
                                       const std::string& description) {
  auto st = db_.prepare_cached(
      "INSERT INTO degradation(scene_id, idx, kind, description, applied_at) VALUES (?1, ?2, ?3, ?4, ?5)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, scene_id).bind(2, idx).bind(3, kind).bind(4, description).bind(5, utc_now_iso8601());
  return insert_returning_id(db_, *st);
}

Result<RowId> Catalog::insert_capture(const CaptureRow& r) {
  auto st = db_.prepare_cached(
      "INSERT INTO capture(scene_id, degradation_id, kind, seq, path, sha256, bytes, width, height, iso, shutter_s,"
      " aperture_f, focal_length_mm, white_balance, camera_serial, captured_at, status, take)"
      " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, r.scene_id)
      .bind(2, r.degradation_id)
      .bind(3, r.kind)
      .bind(4, r.seq)
      .bind(5, r.path)
      .bind(6, r.sha256)
      .bind(7, r.bytes)
      .bind(8, r.width)
      .bind(9, r.height)
      .bind(10, r.exposure.iso)
      .bind(11, r.exposure.shutter_s)
      .bind(12, r.exposure.aperture_f)
      .bind(13, r.exposure.focal_length_mm)
      .bind(14, r.exposure.white_balance)
      .bind(15, r.camera_serial)
      .bind(16, r.captured_at)
      .bind(17, r.status)
      .bind(18, r.take);
  return insert_returning_id(db_, *st);
}

Status Catalog::insert_light_sources(RowId capture_id, const std::vector<LightSourceRow>& sources) {
  auto st = db_.prepare_cached(
      "INSERT INTO light_source(capture_id, idx, x_px, y_px, area_px, peak, saturated) VALUES (?1, ?2, ?3, ?4, ?5, ?6, "
      "?7)");
  if (!st) return std::unexpected(st.error());
  for (size_t i = 0; i < sources.size(); ++i) {
    const auto& s = sources[i];
    st->reset();
    st->bind(1, capture_id)
        .bind(2, static_cast<int>(i))
        .bind(3, s.x_px)
        .bind(4, s.y_px)
        .bind(5, s.area_px)
        .bind(6, s.peak)
        .bind(7, s.saturated ? 1 : 0);
    if (auto r = st->run(); !r) return r;
  }
  return {};
}

Result<RowId> Catalog::insert_pair(const PairRow& r) {
  auto st = db_.prepare_cached(
      "INSERT INTO pair(gt_capture_id, flare_capture_id, dx_px, dy_px, rotation_deg, confidence, scene_change,"
      " settings_match, verdict, reason, checked_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, r.gt_capture_id)
      .bind(2, r.flare_capture_id)
      .bind(3, r.dx_px)
      .bind(4, r.dy_px)
      .bind(5, r.rotation_deg)
      .bind(6, r.confidence)
      .bind(7, r.scene_change ? 1 : 0)
      .bind(8, r.settings_match ? 1 : 0)
      .bind(9, r.verdict)
      .bind(10, r.reason)
      .bind(11, r.checked_at.empty() ? utc_now_iso8601() : r.checked_at);
  return insert_returning_id(db_, *st);
}

Result<RowId> Catalog::append_event(std::optional<RowId> session_id, const std::string& kind,
                                    const std::string& payload_json) {
  auto st = db_.prepare_cached("INSERT INTO event(at, session_id, kind, payload) VALUES (?1, ?2, ?3, ?4)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, utc_now_iso8601()).bind(2, session_id).bind(3, kind).bind(4, payload_json);
  return insert_returning_id(db_, *st);
}

Result<std::vector<PairSummary>> Catalog::pairs_of_session(RowId session_id) {
  auto st = db_.prepare(
      "SELECT p.id, s.idx, d.kind, g.path, f.path, p.dx_px, p.dy_px, p.rotation_deg, p.confidence, p.scene_change,"
      " p.verdict, p.reason FROM pair p JOIN capture f ON f.id = p.flare_capture_id"
      " JOIN capture g ON g.id = p.gt_capture_id JOIN degradation d ON d.id = f.degradation_id"
      " JOIN scene s ON s.id = f.scene_id WHERE s.session_id = ?1 ORDER BY p.id");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id);
  std::vector<PairSummary> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    PairSummary p;
    p.id = st->column_int(0);
    p.scene_idx = static_cast<int>(st->column_int(1));
    p.degradation_kind = st->column_text(2);
    p.gt_path = st->column_text(3);
    p.flare_path = st->column_text(4);
    p.dx_px = st->column_double(5);
    p.dy_px = st->column_double(6);
    p.rotation_deg = st->column_double(7);
    p.confidence = st->column_double(8);
    p.scene_change = st->column_int(9) != 0;
    p.verdict = st->column_text(10);
    p.reason = st->column_text(11);
    out.push_back(std::move(p));
  }
  return out;
}

Result<CatalogStats> Catalog::stats() {
  CatalogStats s;
  auto count = [&](std::string_view sql, std::int64_t& out) -> Status {
    auto v = db_.query_int(sql);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  // The sessions `catalog sessions` lists: a calibration run's session is counted as the run it is.
  if (auto r = count("SELECT count(*) FROM session s WHERE NOT EXISTS (SELECT 1 FROM calibration_run cr WHERE "
                     "cr.session_id = s.id)",
                     s.sessions);
      !r)
    return std::unexpected(r.error());
  if (auto r = count("SELECT count(*) FROM scene", s.scenes); !r) return std::unexpected(r.error());
  if (auto r = count("SELECT count(*) FROM degradation", s.degradations); !r) return std::unexpected(r.error());
  if (auto r = count("SELECT count(*) FROM pair WHERE verdict = 'accepted'", s.pairs_accepted); !r)
    return std::unexpected(r.error());
  if (auto r = count("SELECT count(*) FROM pair WHERE verdict = 'rejected'", s.pairs_rejected); !r)
    return std::unexpected(r.error());
  if (auto r = count("SELECT coalesce(sum(bytes), 0) FROM capture", s.bytes); !r) return std::unexpected(r.error());
  for (const char* kind : {"gt", "flare", "dark", "psf"}) s.captures_by_kind[kind] = 0;
  auto kinds = db_.prepare("SELECT kind, count(*) FROM capture GROUP BY kind");
  if (!kinds) return std::unexpected(kinds.error());
  while (true) {
    auto row = kinds->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    s.captures_by_kind[kinds->column_text(0)] = kinds->column_int(1);
  }
  auto deg = db_.prepare(
      "SELECT d.kind, count(*) FROM pair p JOIN capture f ON f.id = p.flare_capture_id"
      " JOIN degradation d ON d.id = f.degradation_id GROUP BY d.kind");
  if (!deg) return std::unexpected(deg.error());
  while (true) {
    auto row = deg->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    s.pairs_by_degradation[deg->column_text(0)] = deg->column_int(1);
  }
  return s;
}

}  // namespace flarerig
