// Starting and restoring sessions of every kind on an engine core, from a rig: the one place that knows
// which kinds exist. The daemon's worker, the standalone `flarerig calibrate` and the demo use it.
#pragma once
#include "daemon/backends.h"
#include "daemon/engine/calibration_plan.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/plan.h"

namespace flarerig {

Status start_capture(EngineCore& core, Catalog& catalog, Rig& rig, const SessionPlan& plan);
Status start_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const CalibrationPlan& plan);
// The open capture session or calibration run of the dataset, if any, as it was committed.
Status restore_open_session(EngineCore& core, Catalog& catalog, Rig& rig);

}  // namespace flarerig
