// Backend registry: spec strings ("sim", "gphoto2[:PORT]", "grbl:PATH", ...) to device factories.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "drivers/camera.h"
#include "drivers/plate.h"

namespace flarerig {

struct DeviceSpec {
  std::string backend;   // "sim", "gphoto2", "grbl", ...
  std::string argument;  // everything after the first ':' (may be empty)
};

Result<DeviceSpec> parse_device_spec(const std::string& spec);

using CameraFactory = std::function<Result<std::unique_ptr<Camera>>(const std::string& argument)>;
using PlateFactory = std::function<Result<std::unique_ptr<Plate>>(const std::string& argument)>;

// An explicit map of backends; the program that links the backends fills it (see compose/backends.h).
class DeviceRegistry {
 public:
  void add_camera(std::string backend, CameraFactory factory);
  void add_plate(std::string backend, PlateFactory factory);
  Result<std::unique_ptr<Camera>> make_camera(const std::string& spec) const;
  Result<std::unique_ptr<Plate>> make_plate(const std::string& spec) const;
  std::vector<std::string> camera_backends() const;
  std::vector<std::string> plate_backends() const;

 private:
  std::map<std::string, CameraFactory> cameras_;
  std::map<std::string, PlateFactory> plates_;
};

}  // namespace flarerig
