// Sub-pixel translation between two images: gradient-structure images, cross-power spectrum without
// phase normalisation, integer peak, then upsampled-DFT refinement (Guizar-Sicairos et al., 2008).
#pragma once
#include <opencv2/core.hpp>

namespace flarerig {

// Robust noise of the smoothed image's x-gradient (MAD), the floor for local normalisation.
double gradient_noise(const cv::Mat& luminance, double smooth_sigma);

// Complex structure image (CV_32FC2 = gx, gy) of a linear luminance image: smoothed gradients divided by
// the local gradient energy (so veiling glare that halves contrast changes nothing) with `noise_floor`
// keeping flat areas from being amplified; zero wherever `ignore` (CV_8U) is set. highpass_sigma > 0
// subtracts a Gaussian blur of that width first, so smooth glare and haze carry no gradient.
cv::Mat structure_image(const cv::Mat& luminance, const cv::Mat& ignore, double smooth_sigma, double noise_floor,
                        double highpass_sigma = 0);

struct ShiftEstimate {
  double dx = 0, dy = 0;  // b(x) ~ a(x - d)
  double peak = 0;        // correlation at the peak, normalised by sqrt(Ea Eb): 1 = identical structure
  double peak_ratio = 0;  // peak over the best other peak (> 1; near 1 = ambiguous)
  bool valid = false;
};

// Searches integer shifts within +-max_search_px, then refines to 1/upsample px (upsample 1 = integer only).
ShiftEstimate estimate_shift(const cv::Mat& a_structure, const cv::Mat& b_structure, int upsample, int max_search_px);

}  // namespace flarerig
