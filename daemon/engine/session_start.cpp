#include "daemon/engine/session_start.h"

#include "daemon/engine/calibration_kind.h"
#include "daemon/engine/capture_kind.h"

namespace flarerig {

Status start_capture(EngineCore& core, Catalog& catalog, Rig& rig, const SessionPlan& plan) {
  if (core.open()) return fail(ErrorCode::BadInput, "a " + core.kind()->name() + " session is open: finish or abort it first");
  auto begun = CaptureKind::begin(catalog, *rig.camera, *rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return core.start(std::move(begun->first), std::move(begun->second));
}

Status start_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const CalibrationPlan& plan) {
  if (core.open())
    return fail(ErrorCode::BadInput, core.kind()->name() == "capture" ? "a capture session is open: finish or abort it before a calibration run"
                                                                     : "a calibration run is open: finish or abort it first");
  auto begun = CalibrationKind::begin(catalog, *rig.camera, rig.plate.get(), *rig.lens, plan);
  if (!begun) return std::unexpected(begun.error());
  return core.start(std::move(begun->first), std::move(begun->second));
}

Status restore_open_session(EngineCore& core, Catalog& catalog, Rig& rig) {
  auto capture = load_open_session(catalog);
  if (!capture) return std::unexpected(capture.error());
  if (*capture) {
    auto kind = CaptureKind::restore(catalog, *rig.camera, *rig.lens, **capture);
    if (!kind) return std::unexpected(kind.error());
    core.restore(std::move(*kind), (*capture)->state, nlohmann::json::parse((*capture)->cursor_json, nullptr, false));
    return {};
  }
  auto run = load_open_calibration(catalog);
  if (!run) return std::unexpected(run.error());
  if (*run) {
    auto kind = CalibrationKind::restore(catalog, *rig.camera, rig.plate.get(), *rig.lens, **run);
    if (!kind) return std::unexpected(kind.error());
    core.restore(std::move(*kind), (*run)->state, nlohmann::json::parse((*run)->cursor_json, nullptr, false));
  }
  return {};
}

}  // namespace flarerig
