// Spec parsing and lookup; unknown backends get an error that lists the known ones.
#include "drivers/registry.h"

namespace flarerig {
namespace {

template <typename Map>
std::string known(const Map& map) {
  std::string out;
  for (const auto& [name, _] : map) out += (out.empty() ? "" : ", ") + name;
  return out.empty() ? "none" : out;
}

}  // namespace

Result<DeviceSpec> parse_device_spec(const std::string& spec) {
  if (spec.empty()) return fail(ErrorCode::BadInput, "empty device spec");
  auto colon = spec.find(':');
  DeviceSpec out;
  out.backend = spec.substr(0, colon);
  if (colon != std::string::npos) out.argument = spec.substr(colon + 1);
  if (out.backend.empty()) return fail(ErrorCode::BadInput, "device spec '" + spec + "' has no backend name");
  return out;
}

void DeviceRegistry::add_camera(std::string backend, CameraFactory factory) {
  cameras_[std::move(backend)] = std::move(factory);
}
void DeviceRegistry::add_plate(std::string backend, PlateFactory factory) {
  plates_[std::move(backend)] = std::move(factory);
}

Result<std::unique_ptr<Camera>> DeviceRegistry::make_camera(const std::string& spec) const {
  auto parsed = parse_device_spec(spec);
  if (!parsed) return std::unexpected(parsed.error());
  auto it = cameras_.find(parsed->backend);
  if (it == cameras_.end())
    return fail(ErrorCode::BadInput,
                "unknown camera backend '" + parsed->backend + "' (known: " + known(cameras_) + ")");
  return it->second(parsed->argument);
}

Result<std::unique_ptr<Plate>> DeviceRegistry::make_plate(const std::string& spec) const {
  auto parsed = parse_device_spec(spec);
  if (!parsed) return std::unexpected(parsed.error());
  auto it = plates_.find(parsed->backend);
  if (it == plates_.end())
    return fail(ErrorCode::BadInput, "unknown plate backend '" + parsed->backend + "' (known: " + known(plates_) + ")");
  return it->second(parsed->argument);
}

std::vector<std::string> DeviceRegistry::camera_backends() const {
  std::vector<std::string> out;
  for (const auto& [name, _] : cameras_) out.push_back(name);
  return out;
}

std::vector<std::string> DeviceRegistry::plate_backends() const {
  std::vector<std::string> out;
  for (const auto& [name, _] : plates_) out.push_back(name);
  return out;
}

}  // namespace flarerig
