// A field-dependent lens (#19): the PSF of a source depends on where it is in the frame, because the
// contamination sits a distance d in front of the stop and each field angle sees its own footprint of it.
// The geometry (docs/psf-similarity.md, "Geometry"):
//
//   tan(theta) = (p - c) * pixel_pitch / focal_length          (p: image position, c: optical centre)
//   footprint shift on the glass = d * tan(theta)  [mm]   = d * tan(theta) / R  [footprint radii]
//   throughput = cos^4(theta) * (fraction of the footprint inside the glass rim: the cat's eye)
//
// With d = 0 every position gets make_psf_set(lens, grid), the shift-invariant PSF, exactly.
#pragma once
#include <map>
#include <utility>

#include "daemon/optics/pupil_psf.h"

namespace flarerig::optics {

// The sim camera's optics: a 35 mm lens on a 36 mm wide (full-frame) sensor, whatever the pixel count.
struct FieldOptics {
  double focal_length_mm = 35.0;
  double sensor_width_mm = 36.0;
  double pixel_pitch_mm(int frame_width) const { return sensor_width_mm / frame_width; }
};

// tan(theta) along x and y of image point `p` (optical centre = frame centre).
cv::Point2d field_tangent(cv::Point2d p, cv::Size frame, const FieldOptics& optics = {});
// The footprint shift on the glass, in footprint radii, for a field tangent.
cv::Point2d footprint_shift(const LensState& lens, cv::Point2d tan_theta);
// cos^4 of the field angle.
double cos4(cv::Point2d tan_theta);

// PSFs of one lens across the field. The glass is drawn once; PSFs are cached per whole image pixel.
class FieldPsf {
 public:
  FieldPsf(LensState lens, PupilGrid grid);
  const LensState& lens() const { return lens_; }
  // The PSF set for a footprint shifted by `shift` footprint radii (throughput: the cat's eye only):
  // what a synthesis engineer renders templates from.
  PsfSet at_shift(cv::Point2d shift) const;
  // The PSF set at a field angle: footprint d tan(theta), throughput with cos^4.
  PsfSet at_angle(cv::Point2d tan_theta) const;
  // The PSF set of a source at image position `p` of a `frame`-sized image (cached).
  const PsfSet& at_pixel(cv::Point2d p, cv::Size frame, const FieldOptics& optics = {});

 private:
  LensState lens_;
  PupilGrid grid_;
  std::array<GlassLayer, 3> layers_;
  PsfSet on_axis_;  // d = 0: the one PSF
  std::map<std::pair<int, int>, PsfSet> cache_;
};

// One-off: the PSF set of `lens` at a field angle (draws the glass each call; use FieldPsf for many).
PsfSet make_psf_set_at_field(const LensState& lens, const PupilGrid& grid, cv::Point2d tan_theta);

}  // namespace flarerig::optics
