// A sensor calibration's plan (how many darks, the flat ladder, the settings) and its cursor (the phase
// and the next frame), with their JSON forms: plans and cursors carry a version and read missing fields
// with their defaults.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/engine/kinds/capture/plan.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct SensorPlan {
  std::string operator_name = "sensor";
  std::string notes;
  int darks = 16;  // dark frames (lens capped); pairs of them give the read noise
  // Flat pairs, one per exposure: the locked shutter times these factors (the photon transfer curve).
  std::vector<double> ladder = {1.0 / 16, 1.0 / 8, 1.0 / 4, 1.0 / 2, 1.0};
  double hot_sigma = 8;
  SettingsRequest requested;               // what the operator asked for (the rest: as the camera is)
  std::optional<ExposureSettings> locked;  // the night's settings, as start() locked them
};

inline constexpr int kSensorPlanVersion = 1;
Result<SensorPlan> sensor_plan_from_json(const nlohmann::json& j);
nlohmann::json sensor_plan_to_json(const SensorPlan& plan);

enum class SensorPhase { CapLens, Darks, LightPanel, Flats, Analyse, Done };

struct SensorCursor {
  SensorPhase phase = SensorPhase::CapLens;
  int frame = 0;  // the next frame of the phase (flats: 2 per ladder step)
  // The persisted form (the kind's catalogue row): only the core's commit and restore cross it.
  nlohmann::json to_json() const;
  static Result<SensorCursor> from_json(const nlohmann::json& j);
};

inline constexpr int kSensorCursorVersion = 1;

}  // namespace flarerig
