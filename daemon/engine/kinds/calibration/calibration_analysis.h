// The analysis at the end of a calibration run: reads the run's frames back from the catalogue (so a run
// resumed after a crash is analysed exactly like one that never stopped), finds each source, fits the
// plate-mm -> image-px homography, scores the field, writes similarity.json + heatmap.png + field_curve.png +
// contact_sheet.png into the run's folder; store_calibration_outcome() puts points, metrics and summary in
// the catalogue.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/catalog/catalog.h"
#include "daemon/engine/kinds/calibration/calibration_plan.h"

namespace flarerig {

struct CalibrationOutcome {
  nlohmann::json summary;  // similarity.json "summary"
  double homography_rms_px = 0;
  std::string report_dir;  // relative to the dataset root
  int frames = 0;
  nlohmann::json points, homography;  // per-point rows (plan order) and the plate-mm -> px matrix (or null)
};

// Reads the frames and writes the report files; the catalogue is not changed (see below).
Result<CalibrationOutcome> analyse_calibration_run(Catalog& catalog, RowId run_id, const CalibrationPlan& plan,
                                                   const std::string& report_dir);
// Stores points, metrics and summary (inside the caller's transaction: the run's last step).
Status store_calibration_outcome(Catalog& catalog, RowId run_id, const CalibrationOutcome& outcome);

}  // namespace flarerig
