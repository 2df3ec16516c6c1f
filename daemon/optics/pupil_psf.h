// Lens state -> pupil function -> PSF (|FFT(pupil)|^2), per wavelength band, energy-normalised.
#pragma once
#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/optics/lens_state.h"

namespace flarerig::optics {

struct PupilGrid {
  int size = 256;             // N x N samples (the PSF has the same support)
  double oversampling = 2.0;  // N / aperture diameter at the reference wavelength: 2 = Nyquist sampling
};

// Reference band centres (nm), in OpenCV channel order B, G, R.
inline constexpr std::array<double, 3> kBandWavelengthsNm = {465.0, 540.0, 610.0};
inline constexpr double kReferenceWavelengthNm = 540.0;

// Complex pupil (CV_64FC2) at wavelength `nm`. The aperture diameter in samples scales with
// reference/nm so that every band's PSF is sampled on the same sensor pixel grid.
cv::Mat make_pupil(const LensState& lens, const PupilGrid& grid, double wavelength_nm);

// Adds a linear phase ramp (a tilted wavefront) moving the PSF by (dx, dy) pixels: the shift theorem.
void tilt_pupil(cv::Mat& pupil, double dx_px, double dy_px);

// PSF = |DFT(pupil)|^2, centred (fftshift), normalised to unit sum; CV_64FC1 of the grid size.
cv::Mat psf_from_pupil(const cv::Mat& pupil);

// Unnormalised intensity |DFT(pupil)|^2 (for Parseval checks).
cv::Mat raw_intensity(const cv::Mat& pupil);

struct PsfSet {
  std::array<cv::Mat, 3> band;  // B, G, R; CV_32FC1, unit sum, centred at (size/2, size/2)
  // Light reaching the sensor relative to an on-axis source (cos^4 and the cat's eye of a field point; 1
  // on axis and for every shift-invariant lens). The bands stay unit sum: the renderer scales the flux.
  double throughput = 1.0;
  int size() const { return band[0].rows; }
};

PsfSet make_psf_set(const LensState& lens, const PupilGrid& grid);

// The contamination of a field-dependent lens (lens.glass.distance_mm > 0) over its whole protective
// glass at one wavelength, sampled at the pupil grid's spacing: drawn once, read through any footprint.
struct GlassLayer {
  double wavelength_nm = kReferenceWavelengthNm;
  double radius_samples = 0;  // footprint (aperture) radius in samples at this wavelength
  double film_threshold = 0;
  cv::Mat phase, film, ridge;  // CV_64F, square, centred on the optical axis (empty when unused)
};
GlassLayer make_glass_layer(const LensState& lens, const PupilGrid& grid, double wavelength_nm);

// Complex pupil of the footprint shifted by `shift` (in footprint radii) across the glass: the stop
// aperture times the glass's transmission and phase there; what falls beyond the glass's rim is dark (the
// cat's eye). shift (0, 0) is the on-axis footprint of the same glass.
cv::Mat make_pupil(const LensState& lens, const GlassLayer& layer, const PupilGrid& grid, cv::Point2d shift);
// The PSF set of the footprint shifted by `shift` (footprint radii); `layers` from make_glass_layer for
// the three bands. throughput = the fraction of the footprint inside the glass (cos^4 is the caller's:
// field_psf.h).
PsfSet make_psf_set(const LensState& lens, const std::array<GlassLayer, 3>& layers, const PupilGrid& grid,
                    cv::Point2d shift);
// Fraction of the footprint inside the glass rim (1 unless the cat's eye cuts it).
double footprint_inside_glass(const LensState& lens, cv::Point2d shift);

}  // namespace flarerig::optics
