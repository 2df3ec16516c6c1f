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
  // Black background, no scene sources or ghosts (only the plate's LEDs light the frame); the lens takes
  // the preset named by lens_state when there is one. leave_calibration_lab() restores the scene.
  void enter_calibration_lab(const std::string& lens_state) override;
  void leave_calibration_lab() override;

 private:
  std::shared_ptr<optics::SimWorld> world_;
  optics::SceneOptions scene_;
  std::optional<optics::SimWorld> saved_;
};

}  // namespace flarerig::sim
