// The sim rig's slider: a one-axis stage carrying the sim camera (X, mm). Opening it takes the sim world
// to a street with depth (slider_scene.h: a skyline far away, facades near by) — the flat night scene
// has no parallax to show — and a move sets the camera's translation, so the next frame sees every layer
// shifted by its parallax and the ghosts moved against it. The world stays 3D once opened.
#pragma once
#include <memory>

#include "drivers/plate.h"
#include "daemon/optics/night_scene.h"

namespace flarerig::sim {

class SimSlider final : public Plate {
 public:
  SimSlider(std::shared_ptr<optics::SimWorld> world, optics::SceneOptions scene)
      : world_(std::move(world)), scene_(scene) {}
  Status open() override;
  void close() override { open_ = false; }
  Result<PlateInfo> info() override;
  Status home() override { return move_to(0, 0); }
  Status move_to(double x_mm, double y_mm) override;
  Result<PlatePosition> position() override;
  Status set_source(int, double) override { return {}; }  // a slider carries no light source
  Status stop() override { return {}; }
  int moves() const { return moves_; }

 private:
  std::shared_ptr<optics::SimWorld> world_;
  optics::SceneOptions scene_;
  bool open_ = false;
  int moves_ = 0;
};

}  // namespace flarerig::sim
