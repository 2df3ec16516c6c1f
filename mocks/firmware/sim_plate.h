// The "sim" plate backend: a PSFP firmware simulator on a pty, driven by the real PsfpPlate driver, so
// --sim runs the same driver code and line protocol as a real plate.
#pragma once
#include <memory>

#include "drivers/plate.h"
#include "daemon/optics/night_scene.h"

#include <functional>
#include <vector>

namespace flarerig::sim {

Result<std::unique_ptr<Plate>> make_sim_plate();

// How the sim camera sees the plate: plate millimetres to image pixels, LED level to flux.
struct PlateOptics {
  double px_per_mm = 4.0;
  double origin_x_px = 200, origin_y_px = 150;  // image position of plate (0, 0)
  double flux_at_full = 3e4;                    // total flux of one LED at level 4095
  double radius_px = 1.5;
};

// The sim lab of calibration runs (flarerigd --sim, flarerig calibrate --sim): a 140 x 90 mm grid from
// plate (0, 0) covers the middle of a 1024 x 683 frame, with margins for the PSF tails.
inline constexpr PlateOptics kLabPlateOptics{2.8, 288, 180, 1e4, 1.0};
// The same lab for another frame size: the grid covers the same part of the field.
inline PlateOptics lab_plate_optics(int width, int height) {
  PlateOptics o = kLabPlateOptics;
  const double s = width / 1024.0;
  o.px_per_mm *= s;
  o.origin_x_px *= s;
  o.origin_y_px *= height / 683.0;
  return o;
}

struct CoupledSimPlate {
  std::unique_ptr<Plate> plate;                               // the real PSFP driver on the simulator's pty
  std::function<std::vector<optics::LightSource>()> sources;  // lit LEDs, for SimCameraOptions::extra_sources
};

// A sim plate whose lit LEDs appear in the sim camera's frames where the stage has carried them.
Result<CoupledSimPlate> make_coupled_sim_plate(const PlateOptics& optics);

}  // namespace flarerig::sim
