// `flarerig camera --device gphoto2[:PORT] summary|config|files|capture --out DIR`: talk to a tethered
// camera by hand, through the same driver the daemon uses.
#include <cstdio>
#include <memory>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "drivers/core/durable_file.h"
#include "drivers/gphoto2/gphoto2_camera.h"

namespace flarerig::cli {
namespace {

struct CameraArgs {
  std::string device = "gphoto2";
  std::string out = ".";
  bool json = false;
};

Result<std::string> where_of(const std::string& device) {
  if (device == "gphoto2") return std::string();
  if (device.rfind("gphoto2:", 0) == 0) return device.substr(8);
  return fail(ErrorCode::BadInput,
              "camera --device wants gphoto2 or gphoto2:PORT (usb:001,004, ptpip:HOST, disk:DIR, serial=XYZ), got '" +
                  device + "'");
}

int run_camera(const CameraArgs& a, const std::string& what) {
  auto where = where_of(a.device);
  if (!where) return report_error(where.error());
  GPhoto2Camera cam(*where);
  if (auto s = cam.open(); !s) return report_error(s.error());
  nlohmann::json j = {{"model", cam.model()}, {"port", cam.port()}};
  if (auto i = cam.info(); i) j["serial"] = i->serial;
  if (what == "summary") {
    if (auto s = cam.settings(); s)
      j["settings"] = {{"iso", s->iso},
                       {"shutter_s", s->shutter_s},
                       {"aperture_f", s->aperture_f},
                       {"white_balance", s->white_balance}};
  } else if (what == "config") {
    auto lines = cam.config_lines();
    if (!lines) return report_error(lines.error());
    j["config"] = *lines;
  } else if (what == "files") {
    auto files = cam.list_files();
    if (!files) return report_error(files.error());
    j["files"] = *files;
  } else if (what == "capture") {
    std::error_code ec;
    std::filesystem::create_directories(a.out, ec);
    const std::string stamp = fmt::format("{:%Y%m%dT%H%M%S}", fmt::gmtime(std::time(nullptr)));
    const std::filesystem::path temp = std::filesystem::path(a.out) / (".capture-" + stamp + ".part");
    auto frame = cam.capture(temp);
    if (!frame) return report_error(frame.error());
    const std::filesystem::path final_path = std::filesystem::path(a.out) / ("capture-" + stamp + cam.file_extension());
    if (auto s = make_durable(temp, final_path); !s) return report_error(s.error());
    const auto& t = cam.last_timings();
    j["file"] = final_path.string();
    j["size"] = {frame->linear.cols, frame->linear.rows};
    j["timings_ms"] = {
        {"capture", t.capture_ms}, {"events", t.events_ms}, {"download", t.download_ms}, {"decode", t.decode_ms}};
    j["busy_retries"] = t.busy_retries;
  }
  if (a.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s on %s%s\n", cam.model().c_str(), cam.port().c_str(),
                j.contains("serial") && !j["serial"].get<std::string>().empty()
                    ? (", serial " + j["serial"].get<std::string>()).c_str()
                    : "");
    for (const char* key : {"config", "files"})
      if (j.contains(key))
        for (const auto& l : j[key]) std::printf("  %s\n", l.get<std::string>().c_str());
    if (j.contains("settings")) std::printf("  %s\n", j["settings"].dump().c_str());
    if (j.contains("file"))
      std::printf("  wrote %s  %s\n", j["file"].get<std::string>().c_str(), j["timings_ms"].dump().c_str());
  }
  cam.close();
  return 0;
}

}  // namespace

void add_camera_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<CameraArgs>();
  auto* cam =
      app.add_subcommand("camera", "Talk to a tethered camera through libgphoto2: summary, config, files, capture");
  cam->add_option("--device", a->device, "gphoto2 or gphoto2:PORT (usb:001,004 | ptpip:HOST | disk:DIR | serial=XYZ)");
  cam->add_flag("--json", a->json, "Print one JSON object");
  cam->require_subcommand(1);
  cam->fallthrough();
  cam->footer(
      "Examples:\n  flarerig camera summary\n  flarerig camera --device gphoto2:usb:001,004 config\n"
      "  flarerig camera capture --out /tmp/shots --json\n"
      "If the camera is listed by `flarerig devices` but cannot be opened (-53), gvfs holds it: pkill -f gvfs-gphoto2");
  auto* summary = cam->add_subcommand("summary", "Model, port, serial and exposure settings");
  auto* config = cam->add_subcommand("config", "The whole config tree, name = value");
  auto* files = cam->add_subcommand("files", "Every file on the camera");
  auto* capture = cam->add_subcommand("capture", "Capture one frame and download it, with per-step timings");
  capture->add_option("--out", a->out, "Directory for the file");
  for (auto [cmd, name] : {std::pair{summary, "summary"}, std::pair{config, "config"}, std::pair{files, "files"},
                           std::pair{capture, "capture"}}) {
    const std::string what = name;
    cmd->callback([&action, a, what] { action = [a, what] { return run_camera(*a, what); }; });
  }
}

}  // namespace flarerig::cli
