#include "daemon/engine/kinds/sensor/sensor_plan.h"

#include <algorithm>

namespace flarerig {
namespace {

const char* kPhases[] = {"cap_lens", "darks", "light_panel", "flats", "analyse", "done"};

}  // namespace

Result<SensorPlan> sensor_plan_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a sensor plan is a JSON object");
  if (j.contains("version") && j["version"].is_number_integer() && j["version"].get<int>() > kSensorPlanVersion)
    return fail(ErrorCode::BadInput, "this sensor plan was written by a newer flarerig (plan version " +
                                         j["version"].dump() + "): upgrade flarerig to resume it");
  SensorPlan p;
  try {
    p.operator_name = j.value("operator", p.operator_name);
    p.notes = j.value("notes", p.notes);
    p.darks = j.value("darks", p.darks);
    p.ladder = j.value("ladder", p.ladder);
    p.hot_sigma = j.value("hot_sigma", p.hot_sigma);
    if (j.contains("locked") && j["locked"].is_object()) {
      const auto& l = j["locked"];
      ExposureSettings e;
      e.iso = l.value("iso", e.iso);
      e.shutter_s = l.value("shutter_s", e.shutter_s);
      e.aperture_f = l.value("aperture_f", e.aperture_f);
      e.focal_length_mm = l.value("focal_length_mm", e.focal_length_mm);
      e.white_balance = l.value("white_balance", e.white_balance);
      p.locked = e;
    }
  } catch (const nlohmann::json::exception& e) {
    return fail(ErrorCode::BadInput, std::string("sensor plan: ") + e.what());
  }
  auto requested = settings_request_from_json(j.value("settings", nlohmann::json::object()));
  if (!requested) return std::unexpected(requested.error());
  p.requested = *requested;
  if (p.operator_name.empty()) return fail(ErrorCode::BadInput, "sensor plan: the operator's name is empty");
  if (p.darks < 2 || p.darks > 256) return fail(ErrorCode::BadInput, "sensor plan: darks must be 2..256");
  if (p.ladder.size() < 2 || p.ladder.size() > 32)
    return fail(ErrorCode::BadInput, "sensor plan: the flat ladder needs 2..32 exposures");
  if (std::any_of(p.ladder.begin(), p.ladder.end(), [](double f) { return !(f > 0 && f <= 1024); }))
    return fail(ErrorCode::BadInput, "sensor plan: every ladder factor must be in (0, 1024]");
  if (!(p.hot_sigma >= 3)) return fail(ErrorCode::BadInput, "sensor plan: hot_sigma must be at least 3");
  return p;
}

nlohmann::json sensor_plan_to_json(const SensorPlan& p) {
  nlohmann::json j = {{"version", kSensorPlanVersion},
                      {"operator", p.operator_name},
                      {"notes", p.notes},
                      {"darks", p.darks},
                      {"ladder", p.ladder},
                      {"hot_sigma", p.hot_sigma},
                      {"settings", settings_request_to_json(p.requested)}};
  if (p.locked)
    j["locked"] = {{"iso", p.locked->iso},
                   {"shutter_s", p.locked->shutter_s},
                   {"aperture_f", p.locked->aperture_f},
                   {"focal_length_mm", p.locked->focal_length_mm},
                   {"white_balance", p.locked->white_balance}};
  return j;
}

nlohmann::json SensorCursor::to_json() const {
  return {{"version", kSensorCursorVersion}, {"phase", kPhases[static_cast<int>(phase)]}, {"frame", frame}};
}

Result<SensorCursor> SensorCursor::from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::BadInput, "a sensor cursor is a JSON object");
  if (j.contains("version") && j["version"].is_number_integer() && j["version"].get<int>() > kSensorCursorVersion)
    return fail(ErrorCode::BadInput, "this sensor calibration was written by a newer flarerig (cursor version " +
                                         j["version"].dump() + "): upgrade flarerig to resume it");
  SensorCursor c;
  const std::string phase = j.value("phase", std::string(kPhases[0]));
  const auto it = std::find(std::begin(kPhases), std::end(kPhases), phase);
  if (it == std::end(kPhases)) return fail(ErrorCode::BadInput, "unknown sensor calibration phase '" + phase + "'");
  c.phase = static_cast<SensorPhase>(it - std::begin(kPhases));
  c.frame = j.value("frame", 0);
  if (c.frame < 0) return fail(ErrorCode::BadInput, "sensor cursor: negative frame");
  return c;
}

}  // namespace flarerig
