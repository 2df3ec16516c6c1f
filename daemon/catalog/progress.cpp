#include "daemon/catalog/progress.h"

namespace flarerig {

Status save_progress(Catalog& catalog, RowId session_id, const std::string& state, const std::string& cursor_json) {
  auto st = catalog.db().prepare(
      "INSERT INTO session_progress(session_id, state, cursor_json, updated_at) VALUES (?1, ?2, ?3, ?4) "
      "ON CONFLICT(session_id) DO UPDATE SET state = excluded.state, cursor_json = excluded.cursor_json, updated_at = "
      "excluded.updated_at");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id).bind(2, state).bind(3, cursor_json).bind(4, utc_now_iso8601());
  return st->run();
}

Result<std::optional<SessionProgress>> load_open_session(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT s.id, p.state, p.cursor_json, s.plan_json FROM session s JOIN session_progress p ON p.session_id = s.id "
      "WHERE s.status = 'open' ORDER BY s.id DESC LIMIT 1");
  if (!st) return std::unexpected(st.error());
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::optional<SessionProgress>{};
  return std::optional<SessionProgress>{
      SessionProgress{st->column_int(0), st->column_text(1), st->column_text(2), st->column_text(3)}};
}

Result<std::vector<CaptureFile>> all_capture_files(Catalog& catalog) {
  auto st = catalog.db().prepare("SELECT id, path, status FROM capture ORDER BY id");
  if (!st) return std::unexpected(st.error());
  std::vector<CaptureFile> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    out.push_back({st->column_int(0), st->column_text(1), st->column_text(2)});
  }
  return out;
}

Status mark_capture_missing(Catalog& catalog, RowId capture_id) {
  auto st = catalog.db().prepare("UPDATE capture SET status = 'missing' WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id);
  return st->run();
}

Status set_capture_status(Catalog& catalog, RowId capture_id, const std::string& status) {
  auto st = catalog.db().prepare("UPDATE capture SET status = ?2 WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id);
  st->bind(2, status);
  return st->run();
}

Result<StoredCapture> load_capture(Catalog& catalog, RowId capture_id) {
  auto st = catalog.db().prepare(
      "SELECT path, iso, shutter_s, aperture_f, focal_length_mm, white_balance FROM capture WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::NotFound, "no capture " + std::to_string(capture_id) + " in the catalogue");
  StoredCapture c;
  c.path = st->column_text(0);
  c.exposure.iso = static_cast<int>(st->column_int(1));
  c.exposure.shutter_s = st->column_double(2);
  c.exposure.aperture_f = st->column_double(3);
  c.exposure.focal_length_mm = st->column_double(4);
  c.exposure.white_balance = st->column_text(5);
  return c;
}

}  // namespace flarerig
