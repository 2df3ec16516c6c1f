// Sensor calibrations in the catalogue: the calibration (settings, plan, state, cursor, result), the
// link from each dark / flat capture to it, and the lookup the static check uses (the latest finished
// calibration of a camera at given settings).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "daemon/catalog/catalog.h"
#include "daemon/engine/kinds/sensor/sensor_analysis.h"

namespace flarerig {

struct SensorCalibrationRow {
  RowId id = 0, session_id = 0;
  std::string plan_json, state, cursor_json;
};

Result<RowId> create_sensor_calibration(Catalog& catalog, RowId session_id, RowId camera_id,
                                        const ExposureSettings& locked, const std::string& plan_json);
Status save_sensor_state(Catalog& catalog, RowId id, const std::string& state, const std::string& cursor_json);
Result<std::optional<SensorCalibrationRow>> load_open_sensor_calibration(Catalog& catalog);
Status link_sensor_frame(Catalog& catalog, RowId capture_id, RowId calibration_id, const std::string& kind, int idx);

struct SensorFrameRef {
  std::string kind;  // dark | flat
  int idx = 0;
  std::string path;  // relative to the dataset root
  double shutter_s = 0;
};
Result<std::vector<SensorFrameRef>> sensor_frames(Catalog& catalog, RowId calibration_id);
Status store_sensor_result(Catalog& catalog, RowId id, const SensorCalibrationResult& result);

// The newest finished calibration of camera (model, serial) at this ISO (gain and read noise depend on
// it; shutter and aperture do not), if any.
Result<std::optional<SensorCalibrationResult>> sensor_calibration_for(Catalog& catalog, const std::string& model,
                                                                      const std::string& serial, int iso);

}  // namespace flarerig
