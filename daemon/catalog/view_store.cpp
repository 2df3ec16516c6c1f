// view_sequence / view_capture rows: inserts, the open sequence, its state and cursor.
#include "daemon/catalog/view_store.h"

namespace flarerig {

Result<RowId> create_view_sequence(Catalog& catalog, RowId session_id, RowId scene_id, int views, double step_mm,
                                   const std::string& slider, const std::string& plan_json) {
  auto st = catalog.db().prepare(
      "INSERT INTO view_sequence(session_id, scene_id, views, step_mm, slider, plan_json, state, updated_at) VALUES "
      "(?1, ?2, ?3, ?4, ?5, ?6, 'running', ?7)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id)
      .bind(2, scene_id)
      .bind(3, views)
      .bind(4, step_mm)
      .bind(5, slider)
      .bind(6, plan_json)
      .bind(7, utc_now_iso8601());
  if (auto s = st->run(); !s) return std::unexpected(s.error());
  return catalog.db().last_insert_id();
}

Status save_view_sequence_state(Catalog& catalog, RowId sequence_id, const std::string& state,
                                const std::string& cursor_json) {
  auto st =
      catalog.db().prepare("UPDATE view_sequence SET state = ?2, cursor_json = ?3, updated_at = ?4 WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, sequence_id).bind(2, state).bind(3, cursor_json).bind(4, utc_now_iso8601());
  return st->run();
}

Result<std::optional<ViewSequenceRow>> load_open_view_sequence(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT v.id, v.session_id, v.scene_id, v.plan_json, v.state, v.cursor_json FROM view_sequence v JOIN session s "
      "ON s.id = v.session_id "
      "WHERE s.status = 'open' ORDER BY v.id DESC LIMIT 1");
  if (!st) return std::unexpected(st.error());
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::optional<ViewSequenceRow>{};
  return std::optional<ViewSequenceRow>{ViewSequenceRow{st->column_int(0), st->column_int(1), st->column_int(2),
                                                        st->column_text(3), st->column_text(4), st->column_text(5)}};
}

Status insert_view_take(Catalog& catalog, const ViewTakeRow& r) {
  auto st = catalog.db().prepare(
      "INSERT INTO view_capture(capture_id, sequence_id, view_idx, take, slider_mm, sharpness, accepted) VALUES (?1, "
      "?2, ?3, ?4, ?5, ?6, ?7)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, r.capture_id)
      .bind(2, r.sequence_id)
      .bind(3, r.view_idx)
      .bind(4, r.take)
      .bind(5, r.slider_mm)
      .bind(6, r.sharpness)
      .bind(7, r.accepted ? 1 : 0);
  if (auto s = st->run(); !s) return s;
  if (r.view_idx != 0 || !r.accepted) return {};
  auto ref = catalog.db().prepare("UPDATE view_sequence SET reference_capture_id = ?2 WHERE id = ?1");
  if (!ref) return std::unexpected(ref.error());
  ref->bind(1, r.sequence_id).bind(2, r.capture_id);
  return ref->run();
}

Result<std::vector<ViewRef>> accepted_views(Catalog& catalog, RowId sequence_id) {
  auto st = catalog.db().prepare(
      "SELECT c.id, v.view_idx, c.path, v.slider_mm, c.width, c.height, coalesce(c.focal_length_mm, 0) FROM "
      "view_capture v "
      "JOIN capture c ON c.id = v.capture_id WHERE v.sequence_id = ?1 AND v.accepted = 1 ORDER BY v.view_idx");
  if (!st) return std::unexpected(st.error());
  st->bind(1, sequence_id);
  std::vector<ViewRef> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    ViewRef v;
    v.capture_id = st->column_int(0);
    v.view_idx = static_cast<int>(st->column_int(1));
    v.path = st->column_text(2);
    if (!st->column_is_null(3)) v.slider_mm = st->column_double(3);
    v.width = static_cast<int>(st->column_int(4));
    v.height = static_cast<int>(st->column_int(5));
    v.focal_length_mm = st->column_double(6);
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace flarerig
