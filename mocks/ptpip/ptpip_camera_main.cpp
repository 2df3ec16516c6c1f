// flarerig-ptpip-camera: the PTP/IP camera simulator as a process, for the stock gphoto2 CLI, flarerigd
// (--camera gphoto2:ptpip:127.0.0.1:P:P) and benchmarks. Prints "listening on ptpip:127.0.0.1:P:P".
#include <csignal>
#include <cstdio>

#include <CLI/CLI.hpp>

#include "mocks/ptpip/ptpip_camera.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace flarerig::ptpip;
  CLI::App app{
      "flarerig-ptpip-camera: a simulated camera on PTP/IP (TCP, 127.0.0.1) for libgphoto2 and the gphoto2 CLI.\n"
      "Captures are rendered by the physics sim with the current ISO, exposure time and f-number."};
  PtpIpCameraOptions o;
  std::string size = "640x427", faults;
  app.add_option("--port", o.port, "TCP port (0: any free port, printed)");
  app.add_option("--root", o.root, "Also keep a copy of every captured file here");
  app.add_option("--size", size, "Frame size WxH");
  app.add_option("--lens", o.lens, "Sim lens state: clean oil dust fingerprint scratch heavy");
  app.add_option("--seed", o.seed, "Sim scene seed");
  app.add_option("--format", o.format, "tiff (16-bit linear) or jpeg (8-bit sRGB)");
  app.add_option("--serial", o.serial, "Serial number the body reports");
  app.add_option("--object-added-ms", o.object_added_ms,
                 "Trigger to ObjectAdded, ms (a real body: exposure + readout, ~1000)")
      ->capture_default_str();
  app.add_option("--download-mb-s", o.download_mb_s, "Download rate, MB/s (0: unlimited; USB 2 is ~35)")
      ->capture_default_str();
  app.add_flag("--fixed-frame", o.fixed_frame, "Render one frame at start and serve it for every capture (benchmarks)");
  app.add_option("--faults", faults,
                 "busy=N, drop-download@N, slow-ms=MS, stall-capture@N, stuck=iso|shutterspeed|f-number|...");
  app.footer(
      "Example:\n  flarerig-ptpip-camera --port 15740 &\n  HOME=$(mktemp -d) gphoto2 --port "
      "ptpip:127.0.0.1:15740:15740 --camera 'PTP/IP Camera' --summary");
  CLI11_PARSE(app, argc, argv);
  if (std::sscanf(size.c_str(), "%dx%d", &o.size.width, &o.size.height) != 2 || o.size.width < 64 ||
      o.size.height < 64) {
    std::fprintf(stderr, "flarerig-ptpip-camera: --size wants WxH (at least 64x64)\n");
    return 2;
  }
  auto f = parse_ptpip_faults(faults);
  if (!f) {
    std::fprintf(stderr, "flarerig-ptpip-camera: %s\n", f.error().message.c_str());
    return 2;
  }
  o.faults = *f;
  auto cam = PtpIpCamera::start(o);
  if (!cam) {
    std::fprintf(stderr, "flarerig-ptpip-camera: %s\n", cam.error().message.c_str());
    return cam.error().code == flarerig::ErrorCode::Claimed ? 4 : 1;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::printf("listening on %s\n", (*cam)->gphoto2_port().c_str());
  std::fflush(stdout);
  while (!g_stop) pause();
  const auto s = (*cam)->stats();
  std::fprintf(stderr,
               "flarerig-ptpip-camera: %d connections, %d sessions, %d operations, %d captures, %d downloads, %d busy "
               "replies, %d drops\n",
               s.connections, s.sessions, s.operations, s.captures, s.downloads, s.busy_replies, s.drops);
  return 0;
}
