// What is on the lens protective glass: the inputs of the pupil function (DESIGN.md, "Sim camera").
#pragma once
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/core/error.h"

namespace flarerig::optics {

// Coordinates are in units of the aperture radius, centred on the pupil (|u|,|v| <= 1 inside the aperture).
struct DustSpeck {
  double u, v, radius;
};
struct Scratch {
  double u0, v0, u1, v1, width;
};

struct OilFilm {
  double coverage = 0;        // fraction of the aperture covered by the film
  double phase_rms_rad = 0;   // smooth phase error inside the film (at the reference wavelength)
  double correlation = 0.08;  // correlation length of the phase, in aperture radii
  double transmission = 1.0;  // amplitude transmission inside the film
  double ridge_period = 0;    // > 0 for fingerprints: phase ridges with this period (aperture radii)
};

// The protective glass in front of the aperture stop (#19, docs/psf-similarity.md "Geometry"). The
// contamination lies on it; a source at field angle theta sends its beam through a footprint shifted by
// distance_mm * tan(theta), so distance_mm = 0 is the shift-invariant lens (one PSF for the whole field).
struct GlassGeometry {
  double distance_mm = 0;   // d: contaminant layer to the stop
  double radius_mm = 25.0;  // clear radius of the glass (a 52 mm filter): a footprint beyond it is cut (cat's eye)
  double footprint_radius_mm = 35.0 / 16;  // beam footprint radius = entrance pupil radius (35 mm at f/8)
  bool field_dependent() const { return distance_mm > 0; }
  // How far the contamination reaches, in footprint radii (the unit of the pupil coordinates): 1 when the
  // footprint never moves.
  double extent() const { return field_dependent() ? std::max(1.0, radius_mm / footprint_radius_mm) : 1.0; }
};

struct LensState {
  std::string name = "clean";
  std::uint64_t seed = 1;
  std::vector<DustSpeck> dust;
  std::vector<Scratch> scratches;
  OilFilm oil;
  double defocus_waves = 0.05;  // a real lens is never perfect: a little defocus
  GlassGeometry glass;          // where the contamination sits (d = 0: on the stop)
};

// Presets: clean, oil, dust, fingerprint, scratch, heavy (oil + dust + scratch). With a field-dependent
// glass the dust and scratches are spread over the whole glass at the same density (d = 0: exactly the
// aperture's, as before).
Result<LensState> lens_preset(const std::string& name, std::uint64_t seed, const GlassGeometry& glass = {});
// A preset with the glass geometry: "oil", "oil:d=12" (d in mm), "dust:d=8:glass=15" (glass radius, mm).
Result<LensState> lens_from_spec(const std::string& spec, std::uint64_t seed);
const std::vector<std::string>& lens_preset_names();

}  // namespace flarerig::optics
