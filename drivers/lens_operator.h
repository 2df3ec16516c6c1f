// What the operator does to the rig between shots. The capture engine tells it every step it confirms;
// the sim applies it to the sim lens and scene, a real rig has nothing to do (the operator's hands did it).
#pragma once
#include <string>

namespace flarerig {

class LensOperator {
 public:
  virtual ~LensOperator() = default;
  virtual void start_scene(int scene_index) = 0;
  virtual void clean_lens() = 0;
  virtual void apply_degradation(const std::string& kind, int index) = 0;
  // A calibration run: the scene is a dark lab with the plate in front of the lens, and the lens is in
  // `lens_state` (a degradation kind, or "clean"). A real rig: the operator set it up; nothing to do.
  virtual void enter_calibration_lab(const std::string& /*lens_state*/) {}
  virtual void leave_calibration_lab() {}
};

// A real rig: the operator's hands did it; nothing to simulate.
class ManualLensOperator final : public LensOperator {
 public:
  void start_scene(int) override {}
  void clean_lens() override {}
  void apply_degradation(const std::string&, int) override {}
};

}  // namespace flarerig
