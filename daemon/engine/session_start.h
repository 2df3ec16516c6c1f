// Restoring the open session of a dataset, whatever its kind, and the typed starts of the built-in kinds
// for the tools and tests that start one directly (flarerig calibrate, the demo, the bench).
#pragma once
#include "daemon/engine/rig.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/kinds/calibration/calibration_start.h"
#include "daemon/engine/kinds/capture/capture_start.h"
#include "daemon/engine/kinds/multiview/multiview_start.h"

namespace flarerig {

// The open session of the dataset (every registered kind is asked in turn), as it was committed.
Status restore_open_session(EngineCore& core, Catalog& catalog, Rig& rig);

}  // namespace flarerig
