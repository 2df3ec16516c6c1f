// GPhoto2Camera: a tethered camera through libgphoto2 (USB PTP, and PTP/IP with a "ptpip:HOST" port).
#pragma once
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "drivers/camera.h"

struct _Camera;
struct _GPContext;

namespace flarerig {

struct DetectedCamera {
  std::string model;
  std::string port;  // "usb:001,004", "ptpip:192.168.1.10"
};

// Cameras libgphoto2 can see right now (may be empty; an error only if libgphoto2 itself fails).
Result<std::vector<DetectedCamera>> detect_gphoto2_cameras();

struct CaptureTimings {
  double capture_ms = 0, events_ms = 0, download_ms = 0, decode_ms = 0;
  int busy_retries = 0;
  bool reconnected = false;  // the link was lost and re-opened during this capture
};

class GPhoto2Camera final : public Camera {
 public:
  // `where`: "" = the first camera autodetected; a gphoto2 port ("usb:001,004", "ptpip:HOST",
  // "disk:/path" = libgphoto2's Directory Browse camera); or "serial=XYZ" = the camera with that serial
  // number, wherever it is plugged in (survives re-enumeration after a USB reset).
  explicit GPhoto2Camera(std::string where);
  ~GPhoto2Camera() override;
  GPhoto2Camera(const GPhoto2Camera&) = delete;
  GPhoto2Camera& operator=(const GPhoto2Camera&) = delete;

  Status open() override;
  void close() override;
  Result<CameraInfo> info() override;
  Result<ExposureSettings> settings() override;
  Status lock(const ExposureSettings& settings) override;
  Result<Frame> capture(const std::filesystem::path& download_path) override;
  std::string file_extension() const override { return extension_; }

  // Where captures go: "Internal RAM" (default: nothing accumulates on the card) or "Memory card".
  // Set explicitly on every connect when the body has the setting.
  void set_capture_target(std::string target) { capture_target_ = std::move(target); }
  // With the card as target: delete the shot's files from the card after the download (default: keep).
  void set_delete_from_card(bool yes) { delete_from_card_ = yes; }
  // Every file on the camera, as "/folder/name".
  Result<std::vector<std::string>> list_files();
  Status download(const std::string& camera_path, const std::filesystem::path& local_path);
  // The config tree as "name = value" lines (sections as "[label]").
  Result<std::vector<std::string>> config_lines();
  const CaptureTimings& last_timings() const { return timings_; }
  // The longest a capture may take before libgphoto2 is told to cancel (a body that never reports
  // CaptureComplete would otherwise keep libgphoto2's generic capture loop spinning for ever).
  void set_capture_timeout(std::chrono::milliseconds t) { capture_timeout_ = t; }
  // Off: capture() returns the frame undecoded (empty `linear`, the file at `path`), so a pipelined
  // caller can decode on its analysis thread while the next shot is taken.
  void set_decode(bool yes) override { decode_ = yes; }
  const std::string& model() const { return model_; }
  const std::string& port() const { return port_; }

 private:
  Status open_port(const std::string& model, const std::string& port);
  Status drain_events(int timeout_ms);
  Status lock_once(const ExposureSettings& settings);
  Result<std::string> read_text(const char* name);
  // Sets a menu config to the first choice containing one of `wanted_words` (lower case); absent configs
  // are fine, read-only ones that are not already right are an error naming what to set by hand.
  Status set_choice_matching(const char* name, const std::vector<std::string>& wanted_words, const std::string& what);
  Status write_choice(const char* name, double value, std::optional<double> (*parse)(const std::string&),
                      const std::string& shown);

  std::string where_;
  std::string port_;
  std::string model_;
  std::string serial_;
  std::string capture_target_ = "Internal RAM";
  bool delete_from_card_ = false;
  CaptureTimings timings_;
  std::string extension_ = ".jpg";  // learnt from the first captured file's name
  std::chrono::milliseconds capture_timeout_{30000};
  std::chrono::steady_clock::time_point deadline_ = std::chrono::steady_clock::time_point::max();
  bool cancelled_ = false;
  bool decode_ = true;  // the deadline passed during the current call
  friend struct GPhoto2CancelHook;
  _Camera* camera_ = nullptr;
  _GPContext* context_ = nullptr;
};

}  // namespace flarerig
