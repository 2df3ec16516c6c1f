// Calibration runs in the catalogue: the run (plan, state, cursor, homography, summary), its grid points
// (plate position, detected position, metrics) and the link from each psf / dark capture to its point.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct CalibrationRunRow {
  RowId id = 0, session_id = 0;
  std::string lens_state, plan_json, state, cursor_json;
};

struct CalibrationPointXY {
  double x_mm = 0, y_mm = 0;
};

// Inserts the run and one row per grid point (call inside the transaction that creates the session).
Result<RowId> create_calibration_run(Catalog& catalog, RowId session_id, const std::string& lens_state,
                                     const std::string& plan_json, const std::vector<CalibrationPointXY>& points);
Status save_calibration_state(Catalog& catalog, RowId run_id, const std::string& state, const std::string& cursor_json);
// The run whose session is still open (at most one per dataset root), if any.
Result<std::optional<CalibrationRunRow>> load_open_calibration(Catalog& catalog);
// One run by id (any state).
Result<CalibrationRunRow> load_calibration_run(Catalog& catalog, RowId run_id);
Result<RowId> calibration_point_id(Catalog& catalog, RowId run_id, int idx);
Status link_calibration_frame(Catalog& catalog, RowId capture_id, RowId point_id, int exposure_idx);

struct CalibrationFrameRef {
  int point_idx = 0;
  int exposure_idx = 0;  // -1: dark
  std::string path;
  double shutter_s = 0;
  double focal_length_mm = 0, aperture_f = 0;  // as the camera reported them
};
Result<std::vector<CalibrationFrameRef>> calibration_frames(Catalog& catalog, RowId run_id);

// Stores the analysis: per-point metrics from similarity.json "points" (same order as idx), the
// homography and the summary.
Status store_calibration_results(Catalog& catalog, RowId run_id, const nlohmann::json& points,
                                 const nlohmann::json& homography, double homography_rms_px,
                                 const nlohmann::json& summary, const std::string& report_dir);

// Queries: every run (newest first), one run (its row with "summary" parsed), and one run's points.
Result<nlohmann::json> list_calibrations(Catalog& catalog);
Result<nlohmann::json> calibration_run_json(Catalog& catalog, RowId run_id);
Result<nlohmann::json> calibration_points(Catalog& catalog, RowId run_id);

}  // namespace flarerig
