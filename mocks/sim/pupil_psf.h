// Lens state -> pupil function -> PSF (|FFT(pupil)|^2), per wavelength band, energy-normalised.
#pragma once
#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "mocks/sim/lens_state.h"

namespace flarerig::sim {

struct PupilGrid {
  int size = 256;            // N x N samples (the PSF has the same support)
  double oversampling = 2.0; // N / aperture diameter at the reference wavelength: 2 = Nyquist sampling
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
  int size() const { return band[0].rows; }
};

PsfSet make_psf_set(const LensState& lens, const PupilGrid& grid);

}  // namespace flarerig::sim
