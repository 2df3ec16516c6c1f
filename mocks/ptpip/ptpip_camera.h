// A camera that speaks PTP/IP on 127.0.0.1, so the real libgphoto2 (and the stock gphoto2 CLI) can
// connect to it, read and set exposure properties, capture and download — against frames rendered by
// flarerig's physics sim with the *current* properties (ISO and exposure time set brightness and noise,
// the f-number the pupil and so the PSF). Facts of the protocol: ../shared/PTPIP.md.
//
// One listener serves both connections of a session (told apart by their first packet). Replies and data
// chunks never wait longer than the fault asks for; libgphoto2 gives up after 2.5 s.
//
// Images: 16-bit linear TIFF (ObjectFormat 0x380D, IMG_NNNN.TIF) — what the sim sensor produces, read by
// OpenCV in the driver; or 8-bit sRGB JPEG (0x3801, IMG_NNNN.JPG) with --format jpeg.
#pragma once
#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"
#include "daemon/optics/night_scene.h"
#include "daemon/optics/sensor.h"

namespace flarerig::ptpip {

struct PtpIpFaults {
  int busy_ops = 0;            // DeviceBusy (0x2019) on the next N operations
  int drop_download_at = 0;    // the Nth GetObject from now drops both connections half-way through
  int slow_chunk_ms = 0;       // pause before every data chunk of GetObject (keep < 2500)
  int stall_capture_at = 0;    // the Nth InitiateCapture from now never sends ObjectAdded / CaptureComplete
  std::string stuck_property;  // gphoto2 name (iso, shutterspeed, f-number, ...): a set answers OK, changes nothing
};

// "busy=3,drop-download@1,slow-ms=2000,stall-capture@1,stuck=iso" (any subset, comma separated).
Result<PtpIpFaults> parse_ptpip_faults(const std::string& spec);

struct PtpIpCameraOptions {
  int port = 0;  // 0: any free port (see port())
  cv::Size size{640, 427};
  std::uint64_t seed = 7;
  std::string lens = "oil";     // sim lens preset
  double source_flux = 2e4;     // typical total flux of the scene's light sources (lower: unclipped cores)
  std::string format = "tiff";  // tiff | jpeg
  std::filesystem::path root;   // when set, a copy of every captured file goes here
  std::string serial = "FRPTPIP0001";
  // Benchmarks: render one frame at start and serve its bytes for every capture (a camera whose own
  // render time would otherwise hide the capture loop's). The properties still change and read back.
  bool fixed_frame = false;
  // The body's own pace: trigger -> ObjectAdded, and the download rate (0: as fast as the socket goes;
  // a USB-2 body is ~35 MB/s).
  int object_added_ms = 80;
  double download_mb_s = 0;
  PtpIpFaults faults;
  optics::SensorModel sensor;  // the body's sensor (a pedestal, hot pixels: sensor calibration tests)
};

struct PtpIpStats {
  int connections = 0, sessions = 0, operations = 0, captures = 0, downloads = 0, busy_replies = 0, drops = 0,
      refused_values = 0;
};

class PtpIpCamera {
 public:
  static Result<std::unique_ptr<PtpIpCamera>> start(const PtpIpCameraOptions& options);
  ~PtpIpCamera();
  PtpIpCamera(const PtpIpCamera&) = delete;
  PtpIpCamera& operator=(const PtpIpCamera&) = delete;

  int port() const { return port_; }
  std::string gphoto2_port() const { return "ptpip:127.0.0.1:" + std::to_string(port_) + ":" + std::to_string(port_); }
  void set_faults(const PtpIpFaults& faults);
  PtpIpStats stats() const;
  // The world the body renders: a sim lens operator on it caps the lens or lights the panel.
  std::shared_ptr<optics::SimWorld> world() const;
  void stop();

  struct Impl;

 private:
  explicit PtpIpCamera(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace flarerig::ptpip
