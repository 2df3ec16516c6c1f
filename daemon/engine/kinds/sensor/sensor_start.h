// Starting a sensor calibration from a typed plan (tools and tests; the daemon: `sensor {plan}`).
#pragma once
#include "daemon/engine/engine_core.h"
#include "daemon/engine/kinds/sensor/sensor_plan.h"
#include "daemon/engine/rig.h"

namespace flarerig {

Status start_sensor_calibration(EngineCore& core, Catalog& catalog, Rig& rig, const SensorPlan& plan);

}  // namespace flarerig
