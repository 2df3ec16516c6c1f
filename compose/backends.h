// The composition roots' shared half (flarerigd's main and the CLI compose rigs with it; the engine never
// does): the one place that knows every backend, real drivers and sims, in a DeviceRegistry, and that
// assembles a whole rig (camera + plate + the operator's hands) from one description.
#pragma once
#include <filesystem>
#include <cstdint>
#include <memory>
#include <string>

#include "drivers/camera.h"
#include "drivers/lens_operator.h"
#include "drivers/plate.h"
#include "daemon/engine/rig.h"
#include "drivers/registry.h"

namespace flarerig {

// Cameras: "sim[:faults]" (the sim rig's camera; faults as for `flarerig demo --faults`), "gphoto2[:PORT]".
// Plates: "grbl:PATH", "psfp:PATH", "usb:VID:PID[:SERIAL]", "sim" (a PSFP simulator on a pty, driven by
// the real PSFP driver).
DeviceRegistry make_default_registry();

// The rig an engine drives (daemon/engine/rig.h): make_sim_rig and make_rig fill in its device factory.
struct SimRigOptions {
  int width = 1024, height = 683;
  std::uint64_t seed = 7;
  std::string faults;  // "bump@3,disconnect@5", see sim::parse_faults
  bool plate = true;   // the sim plate stands in front of the sim camera (calibration runs)
  int capture_ms = 0;  // how long a sim capture takes (a real body: exposure + readout + download)
  std::filesystem::path
      state_file;  // the sim camera's shot count and pose across restarts (flarerigd: ROOT/.sim/camera.txt)
};

// The sim rig, built here and nowhere else: flarerigd --sim / --camera sim, flarerig calibrate --sim,
// flarerig demo and the tests.
Result<Rig> make_sim_rig(const SimRigOptions& options);
// A rig from device specs: camera "sim[:faults]" is the sim rig (then plate "" or "sim" is its coupled
// plate); any other camera is a real one with the manual lens operator, plate "" = none.
Result<Rig> make_rig(const std::string& camera_spec, const std::string& plate_spec, SimRigOptions sim = {});

}  // namespace flarerig
