// What is on the lens protective glass: the inputs of the pupil function (DESIGN.md, "Sim camera").
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig::sim {

// Coordinates are in units of the aperture radius, centred on the pupil (|u|,|v| <= 1 inside the aperture).
struct DustSpeck { double u, v, radius; };
struct Scratch { double u0, v0, u1, v1, width; };

struct OilFilm {
  double coverage = 0;        // fraction of the aperture covered by the film
  double phase_rms_rad = 0;   // smooth phase error inside the film (at the reference wavelength)
  double correlation = 0.08;  // correlation length of the phase, in aperture radii
  double transmission = 1.0;  // amplitude transmission inside the film
  double ridge_period = 0;    // > 0 for fingerprints: phase ridges with this period (aperture radii)
};

struct LensState {
  std::string name = "clean";
  std::uint64_t seed = 1;
  std::vector<DustSpeck> dust;
  std::vector<Scratch> scratches;
  OilFilm oil;
  double defocus_waves = 0.05;  // a real lens is never perfect: a little defocus
};

// Presets: clean, oil, dust, fingerprint, scratch, heavy (oil + dust + scratch).
Result<LensState> lens_preset(const std::string& name, std::uint64_t seed);
const std::vector<std::string>& lens_preset_names();

}  // namespace flarerig::sim
