// What an engine drives, handed to it by a composition root (flarerigd's main, the CLI, the tests): the
// devices, the operator's hands, and the factory for devices a plan names (a multiview's --slider
// grbl:PORT). The engine never builds a device itself.
#pragma once
#include <memory>
#include <string>

#include "drivers/camera.h"
#include "drivers/lens_operator.h"
#include "drivers/plate.h"
#include "drivers/registry.h"

namespace flarerig {

// On a real rig the lens operator is a no-op (the operator's hands did it); on the sim rig it cleans and
// degrades the sim lens, and the sim plate's lit LEDs show up in the sim frames.
struct Rig {
  std::unique_ptr<Camera> camera;
  std::unique_ptr<Plate> plate;   // may be null: a rig without a point-source plate
  std::unique_ptr<Plate> slider;  // the sim rig's camera slider (multi-view, `--slider sim`); null on a real rig
  std::unique_ptr<LensOperator> lens;
  std::shared_ptr<const DeviceRegistry> devices;  // makes the devices a plan names; null: the rig makes none
  std::string description;
};

}  // namespace flarerig
