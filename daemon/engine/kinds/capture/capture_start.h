// Starting a capture session from a typed plan (tools and tests; the daemon starts it by request).
#pragma once
#include "daemon/engine/rig.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/kinds/capture/plan.h"

namespace flarerig {

Status start_capture(EngineCore& core, Catalog& catalog, Rig& rig, const SessionPlan& plan);

}  // namespace flarerig
