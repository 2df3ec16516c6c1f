// A PSF similarity calibration plan (what to shoot: grid of plate positions x exposure bracket, dark
// frames, settle time, lens state) and its cursor (where the run stands). Both round-trip through JSON:
// the catalogue stores them, the socket API carries the plan.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"
#include "daemon/engine/kinds/capture/plan.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct PlatePoint {
  double x_mm = 0, y_mm = 0;
};

struct CalibrationPlan {
  std::string lens_state;  // label stored with the run: clean, oil, dust, ... or a degradation id
  std::string notes;
  int grid_x = 5, grid_y = 3;  // N x M grid over [origin, origin + span]
  double origin_x_mm = 0, origin_y_mm = 0, span_x_mm = 140, span_y_mm = 90;
  std::vector<PlatePoint> points;      // an explicit list instead of the grid (when not empty)
  std::vector<double> brackets_s;      // shutter times, ascending
  bool dark = true;                    // a dark frame (source off) per point, at the longest exposure
  int settle_ms = 100;                 // wait after each move before the first frame
  int source = 0;                      // which LED of the plate is the point source
  double level = 1.0;                  // its level, 0..1
  int max_radius = 60;                 // largest PSF crop half-size, px (analysis)
  double similarity_threshold = 0.95;  // the field radius is where the similarity first falls below this
  double pixel_pitch_um = 0;           // sensor pixel pitch for field angles and d; 0: a 36 mm wide sensor is assumed
  SettingsRequest requested;           // ISO / aperture / WB asked for (the rest: as the camera is)
  std::optional<ExposureSettings> locked;  // what the run locked (the shutter follows the bracket)
};

Result<CalibrationPlan> calibration_plan_from_json(const nlohmann::json& j);
nlohmann::json calibration_plan_to_json(const CalibrationPlan& plan);

// The plate positions the plan visits, in order (rows of the grid, then columns).
std::vector<PlatePoint> plan_positions(const CalibrationPlan& plan);
// Frames per point: the dark (if any) first, then the bracket.
int frames_per_point(const CalibrationPlan& plan);

// "1/1000,1/100,0.1" -> seconds, ascending; "7x5" -> {7, 5}.
Result<std::vector<double>> parse_brackets(const std::string& s);
Result<std::pair<int, int>> parse_grid(const std::string& s);

struct CalibrationCursor {
  int point = 0;          // next grid point
  int slot = 0;           // next frame of that point (0 .. frames_per_point - 1)
  bool analysed = false;  // the analysis step committed (version 2; version 1 ended with the state 'done')
  // The persisted form (the kind's catalogue row): only the core's commit and restore cross it.
  nlohmann::json to_json() const;
  static Result<CalibrationCursor> from_json(const nlohmann::json& j);
};
inline constexpr int kCalibrationCursorVersion = 2;

nlohmann::json calibration_cursor_to_json(const CalibrationCursor& c);
Result<CalibrationCursor> calibration_cursor_from_json(const nlohmann::json& j);

}  // namespace flarerig
