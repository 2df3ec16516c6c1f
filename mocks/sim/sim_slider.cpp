// SimSlider: the world becomes the slider scene on open; a move is the camera's translation.
#include "mocks/sim/sim_slider.h"

#include "daemon/optics/slider_scene.h"

namespace flarerig::sim {

Status SimSlider::open() {
  if (world_->layers.empty()) {
    optics::LensState lens = world_->lens;  // the lens on the camera stays as it is
    *world_ = optics::make_slider_scene(scene_);
    world_->lens = lens;
  }
  open_ = true;
  return {};
}

Result<PlateInfo> SimSlider::info() {
  if (!open_) return fail(ErrorCode::Disconnected, "sim slider is not open", true);
  return PlateInfo{"flarerig SimSlider", "SLIDER0001", 0, 0, 0, true};
}

Status SimSlider::move_to(double x_mm, double y_mm) {
  if (!open_) return fail(ErrorCode::Disconnected, "sim slider is not open", true);
  if (y_mm != 0) return fail(ErrorCode::BadInput, "the sim slider has one axis (X)");
  if (interrupted()) return fail(ErrorCode::Interrupted, "the slider move was interrupted");
  world_->slider_mm = x_mm;
  ++moves_;
  return {};
}

Result<PlatePosition> SimSlider::position() {
  if (!open_) return fail(ErrorCode::Disconnected, "sim slider is not open", true);
  return PlatePosition{world_->slider_mm, 0};
}

}  // namespace flarerig::sim
