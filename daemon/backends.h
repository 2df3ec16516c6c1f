// The one place that knows every backend: fills a DeviceRegistry with the real drivers and the sims.
#pragma once
#include "drivers/registry.h"

namespace flarerig {

// Cameras: "sim[:faults]" (a sim night scene; faults as for `flarerig demo --faults`), "gphoto2[:PORT]".
// Plates: "grbl:PATH", "psfp:PATH", "usb:VID:PID[:SERIAL]", "sim" (a PSFP simulator on a pty, driven by
// the real PSFP driver).
DeviceRegistry make_default_registry();

}  // namespace flarerig
