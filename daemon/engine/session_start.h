// Starting and restoring sessions of every kind on an engine core, from a rig: the one place that knows
// which kinds exist. The daemon's worker, the standalone `flarerig calibrate` and the demo use it.
#pragma once
#include "daemon/backends.h"
#include "daemon/engine/calibration_plan.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/multiview_plan.h"
#include "daemon/engine/plan.h"

namespace flarerig {

Status start_capture(EngineCore& core, Catalog& catalog, Rig& rig, const SessionPlan& plan);
Status start_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const CalibrationPlan& plan);
// A multi-view sequence; the plan's slider is "" (the operator moves the camera), "sim" (the sim rig's
// slider) or "grbl:PORT" (a GRBL axis through the plate driver).
Status start_multiview(EngineCore& core, Catalog& catalog, Rig& rig, const MultiviewPlan& plan);
// The open capture session, calibration run or multi-view sequence of the dataset, if any, as it was committed.
Status restore_open_session(EngineCore& core, Catalog& catalog, Rig& rig);

}  // namespace flarerig
