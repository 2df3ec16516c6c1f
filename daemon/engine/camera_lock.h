// Locking a camera's exposure for a series and checking that it kept what was locked.
#pragma once
#include <string>

#include "drivers/camera.h"

namespace flarerig {

// The fields lock() sets and a body must keep: ISO, shutter, aperture (1 % tolerance for the rounding
// of a camera's own value table). Focal length and white balance are not locked; a GT and its flare
// shots are still compared on every field by the static check. Empty when they agree.
std::string lock_mismatch(const ExposureSettings& wanted, const ExposureSettings& got);

// open() + lock(settings) + read back.
Status open_and_lock(Camera& camera, const ExposureSettings& settings);

}  // namespace flarerig
