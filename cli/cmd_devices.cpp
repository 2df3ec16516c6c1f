// `flarerig devices`: what the rig computer can see — gphoto2 cameras, serial ports, USB devices —
// and which backends this build has. The first thing to run when a real rig does not answer.
#include <cstdio>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "compose/backends.h"
#ifdef FLARERIG_WITH_GPHOTO2
#include "drivers/gphoto2/gphoto2_camera.h"
#endif
#ifdef FLARERIG_WITH_SERIALPORT
#include "drivers/serial/libserialport_link.h"
#endif
#ifdef FLARERIG_WITH_LIBUSB
#include "drivers/usb/usb_devices.h"
#endif

namespace flarerig::cli {
namespace {

int run_devices(bool json) {
  nlohmann::json out;
  const DeviceRegistry reg = make_default_registry();
  out["camera_backends"] = reg.camera_backends();
  out["plate_backends"] = reg.plate_backends();
  auto section = [&](const char* name, const auto& result, auto to_json) {
    if (!result) {
      out[name] = {{"error", result.error().message}};
      return;
    }
    nlohmann::json list = nlohmann::json::array();
    for (const auto& item : *result) list.push_back(to_json(item));
    out[name] = list;
  };
#ifdef FLARERIG_WITH_GPHOTO2
  section("cameras", detect_gphoto2_cameras(), [](const DetectedCamera& c) {
    nlohmann::json j{{"model", c.model}, {"port", c.port}};
    // The serial survives re-enumeration (gphoto2:serial=...); reading it needs a short open.
    GPhoto2Camera cam(c.port);
    if (auto s = cam.open(); s) {
      if (auto i = cam.info(); i && !i->serial.empty()) j["serial"] = i->serial;
      cam.close();
    } else {
      j["error"] = s.error().message;  // e.g. -53: gvfs holds it
    }
    return j;
  });
#endif
#ifdef FLARERIG_WITH_SERIALPORT
  section("serial_ports", list_serial_ports(), [](const SerialPortInfo& p) {
    return nlohmann::json{
        {"path", p.path}, {"description", p.description}, {"usb_vid", p.usb_vid}, {"usb_pid", p.usb_pid}};
  });
#endif
#ifdef FLARERIG_WITH_LIBUSB
  section("usb", list_usb_devices(), [](const UsbDeviceInfo& d) {
    char id[16];
    std::snprintf(id, sizeof id, "%04x:%04x", d.vid, d.pid);
    return nlohmann::json{{"id", id}, {"bus", d.bus}, {"address", d.address}, {"product", d.product}};
  });
#endif
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("camera backends: %s\nplate backends:  %s\n", nlohmann::json(out["camera_backends"]).dump().c_str(),
              out["plate_backends"].dump().c_str());
  for (const char* name : {"cameras", "serial_ports", "usb"}) {
    if (!out.contains(name)) {
      std::printf("\n%s: (not built in)\n", name);
      continue;
    }
    const auto& s = out[name];
    if (s.is_object()) {
      std::printf("\n%s: error: %s\n", name, s["error"].get<std::string>().c_str());
      continue;
    }
    std::printf("\n%s: %zu\n", name, s.size());
    for (const auto& item : s) std::printf("  %s\n", item.dump().c_str());
  }
  return 0;
}

}  // namespace

void add_devices_command(CLI::App& app, Action& action) {
  auto* cmd =
      app.add_subcommand("devices", "List the cameras (gphoto2), serial ports and USB devices this computer sees");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Print one JSON object");
  cmd->footer(
      "If a camera is missing: is it on and in PTP mode? If it is listed but cannot be opened with -53, "
      "gvfs has claimed it (pkill -f gvfs-gphoto2).");
  cmd->callback([&action, json] { action = [json] { return run_devices(*json); }; });
}

}  // namespace flarerig::cli
