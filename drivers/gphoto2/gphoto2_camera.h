// GPhoto2Camera: a tethered camera through libgphoto2 (USB PTP, and PTP/IP with a "ptpip:HOST" port).
#pragma once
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

class GPhoto2Camera final : public Camera {
 public:
  // port "" = the first camera autodetected; otherwise a gphoto2 port path ("usb:001,004", "ptpip:HOST").
  explicit GPhoto2Camera(std::string port);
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

 private:
  Status drain_events(int timeout_ms);
  Result<std::string> read_text(const char* name);
  Status write_choice(const char* name, double value, std::optional<double> (*parse)(const std::string&), const std::string& shown);

  std::string port_;
  std::string model_;
  std::string extension_ = ".jpg";  // learnt from the first captured file's name
  _Camera* camera_ = nullptr;
  _GPContext* context_ = nullptr;
};

}  // namespace flarerig
