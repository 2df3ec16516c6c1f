#include "daemon/engine/kinds/sensor/sensor_store.h"

#include <nlohmann/json.hpp>

namespace flarerig {

Result<RowId> create_sensor_calibration(Catalog& catalog, RowId session_id, RowId camera_id, const ExposureSettings& e,
                                        const std::string& plan_json) {
  auto st = catalog.db().prepare(
      "INSERT INTO sensor_calibration(session_id, camera_id, iso, shutter_s, aperture_f, plan_json, state, "
      "cursor_json, updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'awaiting_operator', '{}', ?7)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, session_id).bind(2, camera_id).bind(3, e.iso).bind(4, e.shutter_s).bind(5, e.aperture_f);
  st->bind(6, plan_json).bind(7, utc_now_iso8601());
  if (auto s = st->run(); !s) return std::unexpected(s.error());
  return catalog.db().last_insert_id();
}

Status save_sensor_state(Catalog& catalog, RowId id, const std::string& state, const std::string& cursor_json) {
  auto st =
      catalog.db().prepare("UPDATE sensor_calibration SET state = ?2, cursor_json = ?3, updated_at = ?4 WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, id).bind(2, state).bind(3, cursor_json).bind(4, utc_now_iso8601());
  return st->run();
}

Result<std::optional<SensorCalibrationRow>> load_open_sensor_calibration(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT c.id, c.session_id, c.plan_json, c.state, c.cursor_json FROM sensor_calibration c JOIN session s ON "
      "s.id = c.session_id WHERE s.status = 'open' ORDER BY c.id DESC LIMIT 1");
  if (!st) return std::unexpected(st.error());
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::optional<SensorCalibrationRow>{};
  return std::optional<SensorCalibrationRow>{SensorCalibrationRow{
      st->column_int(0), st->column_int(1), st->column_text(2), st->column_text(3), st->column_text(4)}};
}

Status link_sensor_frame(Catalog& catalog, RowId capture_id, RowId calibration_id, const std::string& kind, int idx) {
  auto st =
      catalog.db().prepare("INSERT INTO sensor_frame(capture_id, calibration_id, kind, idx) VALUES (?1, ?2, ?3, ?4)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id).bind(2, calibration_id).bind(3, kind).bind(4, idx);
  return st->run();
}

Result<std::vector<SensorFrameRef>> sensor_frames(Catalog& catalog, RowId calibration_id) {
  auto st = catalog.db().prepare(
      "SELECT f.kind, f.idx, c.path, c.shutter_s FROM sensor_frame f JOIN capture c ON c.id = f.capture_id WHERE "
      "f.calibration_id = ?1 AND c.status = 'ok' ORDER BY f.kind, f.idx");
  if (!st) return std::unexpected(st.error());
  st->bind(1, calibration_id);
  std::vector<SensorFrameRef> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    out.push_back({st->column_text(0), static_cast<int>(st->column_int(1)), st->column_text(2), st->column_double(3)});
  }
  return out;
}

Status store_sensor_result(Catalog& catalog, RowId id, const SensorCalibrationResult& r) {
  const auto j = r.to_json();
  auto st = catalog.db().prepare(
      "UPDATE sensor_calibration SET black_level = ?2, read_noise = ?3, gain_e_per_unit = ?4, e_per_dn = ?5, "
      "read_noise_e = ?6, luminance_read_variance = ?7, luminance_gain = ?8, hot_pixels_json = ?9, ptc_json = ?10 "
      "WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, id).bind(2, r.black_level).bind(3, r.read_noise).bind(4, r.gain_e_per_unit).bind(5, r.e_per_dn);
  st->bind(6, r.read_noise_e).bind(7, r.luminance_read_variance).bind(8, r.luminance_gain);
  st->bind(9, j["hot_pixels"].dump()).bind(10, j["ptc"].dump());
  return st->run();
}

Result<std::optional<SensorCalibrationResult>> sensor_calibration_for(Catalog& catalog, const std::string& model,
                                                                      const std::string& serial, int iso) {
  auto st = catalog.db().prepare(
      "SELECT c.black_level, c.read_noise, c.gain_e_per_unit, c.e_per_dn, c.read_noise_e, c.luminance_read_variance, "
      "c.luminance_gain FROM sensor_calibration c JOIN camera m ON m.id = c.camera_id WHERE m.model = ?1 AND "
      "m.serial = ?2 AND c.iso = ?3 AND c.state = 'done' AND c.gain_e_per_unit IS NOT NULL ORDER BY c.id DESC LIMIT 1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, model).bind(2, serial).bind(3, iso);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row) return std::optional<SensorCalibrationResult>{};
  SensorCalibrationResult r;
  r.black_level = st->column_double(0);
  r.read_noise = st->column_double(1);
  r.gain_e_per_unit = st->column_double(2);
  r.e_per_dn = st->column_double(3);
  r.read_noise_e = st->column_double(4);
  r.luminance_read_variance = st->column_double(5);
  r.luminance_gain = st->column_double(6);
  r.ptc_slope = 1.0 / r.gain_e_per_unit;
  return std::optional<SensorCalibrationResult>{r};
}

}  // namespace flarerig
