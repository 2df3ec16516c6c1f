#include "daemon/backends.h"

#include <memory>

#include "mocks/sim/sim_camera.h"
#ifdef FLARERIG_WITH_GPHOTO2
#include "drivers/gphoto2/gphoto2_camera.h"
#endif

namespace flarerig {

DeviceRegistry make_default_registry() {
  DeviceRegistry r;
  r.add_camera("sim", [](const std::string& arg) -> Result<std::unique_ptr<Camera>> {
    auto faults = sim::parse_faults(arg);
    if (!faults) return std::unexpected(faults.error());
    sim::SimCameraOptions o;
    o.faults = *faults;
    auto world = std::make_shared<sim::SimWorld>(sim::make_night_scene({}));
    return std::unique_ptr<Camera>(std::make_unique<sim::SimCamera>(world, o));
  });
#ifdef FLARERIG_WITH_GPHOTO2
  r.add_camera("gphoto2", [](const std::string& arg) -> Result<std::unique_ptr<Camera>> {
    return std::unique_ptr<Camera>(std::make_unique<GPhoto2Camera>(arg));
  });
#endif
  return r;
}

}  // namespace flarerig
