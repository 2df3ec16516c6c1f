// The one camera interface: real backends (gphoto2) and the sim camera implement it.
#pragma once
#include <filesystem>
#include <string>

#include "drivers/core/error.h"
#include "drivers/core/frame.h"
#include "drivers/core/interrupt.h"

namespace flarerig {

struct CameraInfo {
  std::string model;
  std::string serial;
  std::string port;
};

// A capture wait watches the interrupt (watch()): raised, it ends with ErrorCode::Interrupted and no file.
class Camera : public Interruptible {
 public:
  virtual Status open() = 0;
  virtual void close() = 0;  // idempotent
  virtual Result<CameraInfo> info() = 0;
  virtual Result<ExposureSettings> settings() = 0;
  // Applies the settings and reads them back; a body that silently ignores a value is an error.
  virtual Status lock(const ExposureSettings& settings) = 0;
  // Captures one frame and downloads it to `download_path` (a temporary name the caller makes durable).
  virtual Result<Frame> capture(const std::filesystem::path& download_path) = 0;
  // File extension of what capture() writes (".png", ".nef", ...).
  virtual std::string file_extension() const = 0;
  // Whether capture() decodes the downloaded file into Frame::linear (default: yes). A pipelined caller
  // turns it off and decodes on its analysis thread; a camera that renders its frames (the sim) has them
  // in memory anyway and may keep filling `linear`.
  virtual void set_decode(bool yes) { (void)yes; }
};

}  // namespace flarerig
