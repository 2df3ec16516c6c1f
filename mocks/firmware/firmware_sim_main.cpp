// flarerig-firmware-sim grbl|psfp: a plate simulator on a pseudo-terminal for trying the real drivers by
// hand (`flarerig plate --device grbl:$(...)`). Prints the pty path, serves until SIGTERM / Ctrl-C.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "mocks/firmware/grbl_firmware.h"
#include "mocks/firmware/psfp_firmware.h"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  const std::string kind = argc > 1 ? argv[1] : "";
  std::unique_ptr<flarerig::sim::PtyFirmware> fw;
  if (kind == "grbl")
    fw = std::make_unique<flarerig::sim::GrblFirmware>();
  else if (kind == "psfp")
    fw = std::make_unique<flarerig::sim::PsfpFirmware>();
  else {
    std::fprintf(stderr,
                 "usage: flarerig-firmware-sim grbl|psfp\n  prints the pseudo-terminal to open, e.g.\n"
                 "  flarerig plate --device grbl:$(flarerig-firmware-sim grbl & sleep 0.2; ...) status\n");
    return 2;
  }
  if (!fw->start()) {
    std::fprintf(stderr, "flarerig-firmware-sim: no pseudo-terminal available\n");
    return 1;
  }
  std::printf("%s\n", fw->pty_path().c_str());
  std::fflush(stdout);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return 0;
}
