#include "daemon/engine/camera_lock.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace flarerig {

std::string lock_mismatch(const ExposureSettings& w, const ExposureSettings& g) {
  auto near = [](double a, double b) { return std::abs(a - b) <= 0.01 * std::max(std::abs(a), std::abs(b)); };
  std::string out;
  auto add = [&](const std::string& s) { out += (out.empty() ? "" : ", ") + s; };
  if (w.iso != g.iso) add(fmt::format("ISO {} -> {}", w.iso, g.iso));
  if (!near(w.shutter_s, g.shutter_s)) add(fmt::format("shutter {:g} s -> {:g} s", w.shutter_s, g.shutter_s));
  if (!near(w.aperture_f, g.aperture_f)) add(fmt::format("aperture f/{:g} -> f/{:g}", w.aperture_f, g.aperture_f));
  return out;
}

Status open_and_lock(Camera& camera, const ExposureSettings& settings) {
  if (auto s = camera.open(); !s) return s;
  if (auto s = camera.lock(settings); !s) return s;
  auto back = camera.settings();
  if (!back) return std::unexpected(back.error());
  if (auto diff = lock_mismatch(settings, *back); !diff.empty())
    return fail(ErrorCode::Protocol,
                "the camera did not keep the locked settings: " + diff + " (is the mode dial on M?)");
  return {};
}

}  // namespace flarerig
