#include "mocks/sim/sim_lens_operator.h"

#include "daemon/optics/lens_state.h"

namespace flarerig::sim {

void SimLensOperator::start_scene(int index) {
  optics::SceneOptions o = scene_;
  o.seed = scene_.seed + 101 * static_cast<std::uint64_t>(index);
  const optics::LensState lens = world_->lens;
  *world_ = optics::make_night_scene(o);
  world_->lens = lens;
}

void SimLensOperator::clean_lens() { world_->lens = *optics::lens_preset("clean", world_->seed); }

void SimLensOperator::apply_degradation(const std::string& kind, int index) {
  auto lens =
      optics::lens_preset(kind == "other" ? "heavy" : kind, world_->seed * 13 + static_cast<std::uint64_t>(index));
  world_->lens = lens ? *lens : *optics::lens_preset("heavy", world_->seed);
}

void SimLensOperator::session_began(const std::string& kind, const std::string& lens_state) {
  if (kind != "calibration") return;  // the sim's world model: only a PSF calibration runs in the dark lab
  if (!saved_) saved_ = *world_;
  world_->background = cv::Mat::zeros(world_->background.size(), CV_32FC3);
  world_->sources.clear();
  world_->ghosts.clear();
  if (auto lens = optics::lens_from_spec(lens_state, 5)) world_->lens = *lens;  // "oil", "oil:d=12", ...
}

void SimLensOperator::session_ended() {
  if (!saved_) return;
  const optics::LensState lens = world_->lens;
  *world_ = *saved_;
  world_->lens = lens;
  saved_.reset();
}

void SimLensOperator::cover_lens(LensCover cover) {
  if (cover == LensCover::None) {
    if (uncovered_) *world_ = *uncovered_;
    uncovered_.reset();
    return;
  }
  if (!uncovered_) uncovered_ = *world_;
  const double level = cover == LensCover::Cap ? 0.0 : panel_radiance;
  world_->background = cv::Mat(world_->background.size(), CV_32FC3, cv::Scalar::all(level));
  world_->sources.clear();
  world_->ghosts.clear();
  world_->layers.clear();
}

}  // namespace flarerig::sim
