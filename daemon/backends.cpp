#include "daemon/backends.h"

#include <memory>

#include "drivers/plate/grbl_plate.h"
#include "drivers/plate/psfp_plate.h"
#ifdef FLARERIG_WITH_LIBUSB
#include "drivers/plate/usb_plate.h"
#include "drivers/usb/usb_devices.h"
#endif
#include "mocks/firmware/sim_plate.h"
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
  auto need_path = [](const std::string& kind, const std::string& arg) -> Status {
    if (arg.empty()) return fail(ErrorCode::BadInput, kind + " plate needs a port: " + kind + ":/dev/ttyUSB0 (see `flarerig devices`)");
    return {};
  };
  r.add_plate("grbl", [need_path](const std::string& arg) -> Result<std::unique_ptr<Plate>> {
    if (auto s = need_path("grbl", arg); !s) return std::unexpected(s.error());
    return std::unique_ptr<Plate>(std::make_unique<GrblPlate>(arg));
  });
  r.add_plate("psfp", [need_path](const std::string& arg) -> Result<std::unique_ptr<Plate>> {
    if (auto s = need_path("psfp", arg); !s) return std::unexpected(s.error());
    return std::unique_ptr<Plate>(std::make_unique<PsfpPlate>(arg));
  });
  r.add_plate("sim", [](const std::string&) { return sim::make_sim_plate(); });
#ifdef FLARERIG_WITH_LIBUSB
  r.add_plate("usb", [](const std::string& arg) -> Result<std::unique_ptr<Plate>> {
    // VID:PID[:SERIAL]
    const auto second = arg.find(':', arg.find(':') + 1);
    auto ids = parse_vid_pid(arg.substr(0, second));
    if (!ids) return std::unexpected(ids.error());
    return std::unique_ptr<Plate>(UsbPlate::for_device(ids->first, ids->second, second == std::string::npos ? "" : arg.substr(second + 1)));
  });
#endif
  return r;
}

}  // namespace flarerig
