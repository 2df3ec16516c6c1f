// What the operator does to the rig between shots. The capture engine tells it every step it confirms;
// the sim applies it to the sim lens and scene, a real rig has nothing to do (the operator's hands did it).
#pragma once
#include <string>

namespace flarerig {

// What the operator put over the lens: nothing (the scene), the lens cap (no light: dark frames) or a
// light panel / diffuser (even light: flat frames).
enum class LensCover { None, Cap, LightPanel };

class LensOperator {
 public:
  virtual ~LensOperator() = default;
  virtual void start_scene(int scene_index) = 0;
  virtual void clean_lens() = 0;
  virtual void apply_degradation(const std::string& kind, int index) = 0;
  // A session of `kind` (its registered name) began with the lens in `lens_state` ("" as it is, a
  // degradation kind, "clean", ...), and ended (done, aborted, or the daemon let it go). A real rig: the
  // operator set it up; nothing to do. The sim sets its world up for the kind.
  virtual void session_began(const std::string& /*kind*/, const std::string& /*lens_state*/) {}
  virtual void session_ended() {}
  // A sensor calibration's prompts: the operator capped the lens, put the light panel on, or took it off.
  virtual void cover_lens(LensCover /*cover*/) {}
};

// A real rig: the operator's hands did it; nothing to simulate.
class ManualLensOperator final : public LensOperator {
 public:
  void start_scene(int) override {}
  void clean_lens() override {}
  void apply_degradation(const std::string&, int) override {}
};

}  // namespace flarerig
