// The operator's hands on the simulated rig: cleaning and degrading the sim lens, choosing the scene.
#pragma once
#include <memory>
#include <optional>

#include "drivers/lens_operator.h"
#include "daemon/optics/night_scene.h"

namespace flarerig::sim {

class SimLensOperator final : public LensOperator {
 public:
  SimLensOperator(std::shared_ptr<optics::SimWorld> world, optics::SceneOptions scene)
      : world_(std::move(world)), scene_(scene) {}
  void start_scene(int index) override;
  void clean_lens() override;
  void apply_degradation(const std::string& kind, int index) override;
  // A calibration run happens in a dark lab: black background, no scene sources or ghosts (only the
  // plate's LEDs light the frame); the lens takes the preset named by lens_state when there is one.
  // session_ended() restores the scene.
  void session_began(const std::string& kind, const std::string& lens_state) override;
  void session_ended() override;
  // The cap: a black world; the light panel: an even one at `panel_radiance` (no sources, no ghosts).
  // None puts the scene back.
  void cover_lens(LensCover cover) override;
  double panel_radiance = 0.3;  // at the sim camera's default ISO 400, 1/4 s, f/8: 0.3 of white

 private:
  std::shared_ptr<optics::SimWorld> world_;
  optics::SceneOptions scene_;
  std::optional<optics::SimWorld> saved_;
  std::optional<optics::SimWorld> uncovered_;  // the world before the cap or the panel
};

}  // namespace flarerig::sim
