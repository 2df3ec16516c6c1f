#include "daemon/catalog/calibration_store.h"

#include "daemon/catalog/query_terms.h"

namespace flarerig {
namespace {

Result<nlohmann::json> rows_as_json(Statement& st) {
  nlohmann::json out = nlohmann::json::array();
  for (;;) {
    auto row = st.step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    nlohmann::json r;
    for (int c = 0; c < st.column_count(); ++c) {
      const std::string name = st.column_name(c);
      nlohmann::json v = sql_value_to_json(st.column_value(c));
      if (name.size() > 5 && name.ends_with("_json") && v.is_string()) {
        r[name.substr(0, name.size() - 5)] = nlohmann::json::parse(v.get<std::string>(), nullptr, false);
      } else {
        r[name] = v;
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

Result<RowId> create_calibration_run(Catalog& catalog, RowId session_id, const std::string& lens_state,
                                     const std::string& plan_json, const std::vector<CalibrationPointXY>& points) {
  auto st = catalog.db().prepare(
      "INSERT INTO calibration_run(session_id, lens_state, plan_json, state, cursor_json, updated_at) VALUES (?1, ?2, "
      "?3, 'running', '{}', ?4)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id).bind(2, lens_state).bind(3, plan_json).bind(4, utc_now_iso8601());
  if (auto s = st->run(); !s) return std::unexpected(s.error());
  const RowId run = catalog.db().last_insert_id();
  auto pt = catalog.db().prepare(
      "INSERT INTO calibration_point(run_id, idx, plate_x_mm, plate_y_mm) VALUES (?1, ?2, ?3, ?4)");
  if (!pt) return std::unexpected(pt.error());
  for (size_t i = 0; i < points.size(); ++i) {
    pt->reset();
    pt->bind(1, run).bind(2, static_cast<int>(i)).bind(3, points[i].x_mm).bind(4, points[i].y_mm);
    if (auto s = pt->run(); !s) return std::unexpected(s.error());
  }
  return run;
}

Status save_calibration_state(Catalog& catalog, RowId run_id, const std::string& state,
                              const std::string& cursor_json) {
  auto st =
      catalog.db().prepare("UPDATE calibration_run SET state = ?2, cursor_json = ?3, updated_at = ?4 WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id).bind(2, state).bind(3, cursor_json).bind(4, utc_now_iso8601());
  return st->run();
}

Result<std::optional<CalibrationRunRow>> load_open_calibration(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT c.id, c.session_id, c.lens_state, c.plan_json, c.state, c.cursor_json FROM calibration_run c JOIN "
      "session s ON s.id = c.session_id "
      "WHERE s.status = 'open' ORDER BY c.id DESC LIMIT 1");
  if (!st) return std::unexpected(st.error());
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::optional<CalibrationRunRow>{};
  return std::optional<CalibrationRunRow>{CalibrationRunRow{st->column_int(0), st->column_int(1), st->column_text(2),
                                                            st->column_text(3), st->column_text(4),
                                                            st->column_text(5)}};
}

Result<CalibrationRunRow> load_calibration_run(Catalog& catalog, RowId run_id) {
  auto st = catalog.db().prepare(
      "SELECT id, session_id, lens_state, plan_json, state, cursor_json FROM calibration_run WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row)
    return fail(ErrorCode::NotFound,
                "no calibration run " + std::to_string(run_id) + " (see `flarerig catalog calibrations`)");
  return CalibrationRunRow{st->column_int(0),  st->column_int(1),  st->column_text(2),
                           st->column_text(3), st->column_text(4), st->column_text(5)};
}

Result<RowId> calibration_point_id(Catalog& catalog, RowId run_id, int idx) {
  auto st = catalog.db().prepare("SELECT id FROM calibration_point WHERE run_id = ?1 AND idx = ?2");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id).bind(2, idx);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row)
    return fail(ErrorCode::NotFound,
                "calibration run " + std::to_string(run_id) + " has no point " + std::to_string(idx));
  return st->column_int(0);
}

Status link_calibration_frame(Catalog& catalog, RowId capture_id, RowId point_id, int exposure_idx) {
  auto st =
      catalog.db().prepare("INSERT INTO calibration_frame(capture_id, point_id, exposure_idx) VALUES (?1, ?2, ?3)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id).bind(2, point_id).bind(3, exposure_idx);
  return st->run();
}

Result<std::vector<CalibrationFrameRef>> calibration_frames(Catalog& catalog, RowId run_id) {
  auto st = catalog.db().prepare(
      "SELECT p.idx, f.exposure_idx, c.path, c.shutter_s, c.focal_length_mm, c.aperture_f FROM calibration_frame f "
      "JOIN calibration_point p ON p.id = f.point_id "
      "JOIN capture c ON c.id = f.capture_id WHERE p.run_id = ?1 AND c.status = 'ok' ORDER BY p.idx, f.exposure_idx");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id);
  std::vector<CalibrationFrameRef> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    out.push_back({static_cast<int>(st->column_int(0)), static_cast<int>(st->column_int(1)), st->column_text(2),
                   st->column_double(3), st->column_double(4), st->column_double(5)});
  }
  return out;
}

Status store_calibration_results(Catalog& catalog, RowId run_id, const nlohmann::json& points,
                                 const nlohmann::json& homography, double homography_rms_px,
                                 const nlohmann::json& summary, const std::string& report_dir) {
  auto st = catalog.db().prepare(
      "UPDATE calibration_point SET x_px = ?3, y_px = ?4, ok = ?5, truncated = ?6, clipped = ?7, log_ncc = ?8, "
      "spectrum_ncc = ?9, "
      "ee50_px = ?10, ee80_px = ?11, ee95_px = ?12, ee80_ratio = ?13, streak_deg = ?14, streak_coherence = ?15, reason "
      "= ?16 "
      "WHERE run_id = ?1 AND idx = ?2");
  if (!st) return std::unexpected(st.error());
  auto num = [](const nlohmann::json& j, const char* k) {
    return j.contains(k) && j[k].is_number() ? std::optional<double>(j[k].get<double>()) : std::nullopt;
  };
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    st->reset();
    st->bind(1, run_id).bind(2, static_cast<int>(i));
    st->bind(3, num(p, "centroid_x").has_value() ? num(p, "centroid_x") : num(p, "x_px"));
    st->bind(4, num(p, "centroid_y").has_value() ? num(p, "centroid_y") : num(p, "y_px"));
    st->bind(5, p.value("ok", false) ? 1 : 0)
        .bind(6, p.value("truncated", false) ? 1 : 0)
        .bind(7, p.value("clipped", false) ? 1 : 0);
    st->bind(8, num(p, "log_ncc"))
        .bind(9, num(p, "spectrum"))
        .bind(10, num(p, "ee50"))
        .bind(11, num(p, "ee80"))
        .bind(12, num(p, "ee95"));
    st->bind(13, num(p, "ee80_ratio"))
        .bind(14, num(p, "streak_deg"))
        .bind(15, num(p, "streak_coherence"))
        .bind(16, p.value("reason", std::string()));
    if (auto s = st->run(); !s) return s;
  }
  auto run = catalog.db().prepare(
      "UPDATE calibration_run SET homography_json = ?2, homography_rms_px = ?3, summary_json = ?4, report_dir = ?5, "
      "updated_at = ?6 WHERE id = ?1");
  if (!run) return std::unexpected(run.error());
  run->bind(1, run_id)
      .bind(2, homography.dump())
      .bind(3, homography_rms_px)
      .bind(4, summary.dump())
      .bind(5, report_dir)
      .bind(6, utc_now_iso8601());
  return run->run();
}

Result<nlohmann::json> list_calibrations(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT c.id, c.session_id, c.lens_state, c.state, s.started_at, s.ended_at, (SELECT count(*) FROM "
      "calibration_point p WHERE p.run_id = c.id) AS points, "
      "(SELECT count(*) FROM calibration_frame f JOIN calibration_point p ON p.id = f.point_id WHERE p.run_id = c.id) "
      "AS frames, "
      "(SELECT min(log_ncc) FROM calibration_point p WHERE p.run_id = c.id) AS min_log_ncc, c.homography_rms_px, "
      "c.report_dir, c.summary_json "
      "FROM calibration_run c JOIN session s ON s.id = c.session_id ORDER BY c.id DESC");
  if (!st) return std::unexpected(st.error());
  return rows_as_json(*st);
}

Result<nlohmann::json> calibration_run_json(Catalog& catalog, RowId run_id) {
  auto st = catalog.db().prepare(
      "SELECT c.id, c.session_id, c.lens_state, c.state, c.homography_rms_px, c.report_dir, c.summary_json FROM "
      "calibration_run c WHERE c.id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id);
  auto rows = rows_as_json(*st);
  if (!rows) return std::unexpected(rows.error());
  if (rows->empty())
    return fail(ErrorCode::NotFound,
                "no calibration run " + std::to_string(run_id) + " (see `flarerig catalog calibrations`)");
  return (*rows)[0];
}

Result<nlohmann::json> calibration_points(Catalog& catalog, RowId run_id) {
  auto exists = catalog.db().prepare("SELECT 1 FROM calibration_run WHERE id = ?1");
  if (!exists) return std::unexpected(exists.error());
  exists->bind(1, run_id);
  auto row = exists->step();
  if (!row) return std::unexpected(row.error());
  if (!*row)
    return fail(ErrorCode::NotFound,
                "no calibration run " + std::to_string(run_id) + " (see `flarerig catalog calibrations`)");
  auto st = catalog.db().prepare(
      "SELECT idx, plate_x_mm, plate_y_mm, x_px, y_px, ok, truncated, clipped, log_ncc, spectrum_ncc, ee50_px, "
      "ee80_px, ee95_px, ee80_ratio, "
      "streak_deg, streak_coherence, reason FROM calibration_point WHERE run_id = ?1 ORDER BY idx");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id);
  return rows_as_json(*st);
}

}  // namespace flarerig
