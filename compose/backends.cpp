#include "compose/backends.h"

#include <memory>

#include "drivers/plate/grbl_plate.h"
#include "drivers/plate/psfp_plate.h"
#ifdef FLARERIG_WITH_LIBUSB
#include "drivers/plate/usb_plate.h"
#include "drivers/usb/usb_devices.h"
#endif
#include "mocks/firmware/sim_plate.h"
#include "mocks/sim/sim_camera.h"
#include "mocks/sim/sim_slider.h"
#include "mocks/sim/sim_lens_operator.h"
#ifdef FLARERIG_WITH_GPHOTO2
#include "drivers/gphoto2/gphoto2_camera.h"
#endif

namespace flarerig {

DeviceRegistry make_default_registry() {
  DeviceRegistry r;
  r.add_camera("sim", [](const std::string& arg) -> Result<std::unique_ptr<Camera>> {
    SimRigOptions o;
    o.faults = arg;
    o.plate = false;
    auto rig = make_sim_rig(o);
    if (!rig) return std::unexpected(rig.error());
    return std::move(rig->camera);
  });
#ifdef FLARERIG_WITH_GPHOTO2
  r.add_camera("gphoto2", [](const std::string& arg) -> Result<std::unique_ptr<Camera>> {
    return std::unique_ptr<Camera>(std::make_unique<GPhoto2Camera>(arg));
  });
#endif
  auto need_path = [](const std::string& kind, const std::string& arg) -> Status {
    if (arg.empty())
      return fail(ErrorCode::BadInput,
                  kind + " plate needs a port: " + kind + ":/dev/ttyUSB0 (see `flarerig devices`)");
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
    return std::unique_ptr<Plate>(
        UsbPlate::for_device(ids->first, ids->second, second == std::string::npos ? "" : arg.substr(second + 1)));
  });
#endif
  return r;
}

Result<Rig> make_sim_rig(const SimRigOptions& so) {
  if (so.width < 128 || so.height < 128) return fail(ErrorCode::BadInput, "the sim frame must be at least 128x128");
  auto faults = sim::parse_faults(so.faults);
  if (!faults) return std::unexpected(faults.error());
  optics::SceneOptions scene;
  scene.size = {so.width, so.height};
  scene.seed = so.seed;
  auto world = std::make_shared<optics::SimWorld>(optics::make_night_scene(scene));
  sim::SimCameraOptions o;
  o.faults = *faults;
  o.capture_ms = so.capture_ms;
  o.state_file = so.state_file;
  Rig rig;
  rig.devices = std::make_shared<const DeviceRegistry>(make_default_registry());
  if (so.plate) {
    // The sim plate stands in front of the sim camera: what the plate driver lights and moves shows up in frames.
    auto coupled = sim::make_coupled_sim_plate(sim::lab_plate_optics(so.width, so.height));
    if (!coupled) return std::unexpected(coupled.error());
    rig.plate = std::move(coupled->plate);
    o.extra_sources = coupled->sources;
  }
  rig.camera = std::make_unique<sim::SimCamera>(world, o);
  rig.slider = std::make_unique<sim::SimSlider>(world, scene);
  rig.lens = std::make_unique<sim::SimLensOperator>(world, scene);
  rig.description = "sim rig " + std::to_string(so.width) + "x" + std::to_string(so.height) +
                    (so.faults.empty() ? "" : ", faults " + so.faults);
  return rig;
}

Result<Rig> make_rig(const std::string& camera_spec, const std::string& plate_spec, SimRigOptions so) {
  auto spec = parse_device_spec(camera_spec);
  if (!spec) return std::unexpected(spec.error());
  auto registry = std::make_shared<const DeviceRegistry>(make_default_registry());
  if (spec->backend == "sim") {
    if (!spec->argument.empty()) so.faults = spec->argument;
    so.plate = plate_spec.empty() || plate_spec == "sim";
    auto rig = make_sim_rig(so);
    if (!rig || so.plate) return rig;
    auto p = registry->make_plate(plate_spec);
    if (!p) return std::unexpected(p.error());
    rig->plate = std::move(*p);
    return rig;
  }
  Rig rig;
  rig.devices = registry;
  auto c = registry->make_camera(camera_spec);
  if (!c) return std::unexpected(c.error());
  rig.camera = std::move(*c);
  if (!plate_spec.empty()) {
    auto p = registry->make_plate(plate_spec);
    if (!p) return std::unexpected(p.error());
    rig.plate = std::move(*p);
  }
  rig.lens = std::make_unique<ManualLensOperator>();
  rig.description = camera_spec + (plate_spec.empty() ? "" : " + " + plate_spec);
  return rig;
}

}  // namespace flarerig
