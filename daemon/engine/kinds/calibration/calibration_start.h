// Starting a PSF similarity calibration run from a typed plan (tools and tests; the daemon: by request).
#pragma once
#include "daemon/engine/rig.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/kinds/calibration/calibration_plan.h"

namespace flarerig {

Status start_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const CalibrationPlan& plan);

}  // namespace flarerig
