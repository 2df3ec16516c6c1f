// Starting a multi-view sequence from a typed plan (tools and tests; the daemon: by request). The plan's
// slider is "" (the operator moves the camera), "sim" (the sim rig's slider) or "grbl:PORT".
#pragma once
#include "daemon/engine/rig.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/kinds/multiview/multiview_plan.h"

namespace flarerig {

Status start_multiview(EngineCore& core, Catalog& catalog, Rig& rig, const MultiviewPlan& plan);

}  // namespace flarerig
