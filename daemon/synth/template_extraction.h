// The flare a degraded lens added to one pair, measured without the frames' noise: flare − GT with the
// flare frame warped onto the GT by the static check's motion, each pixel's noise from the two frames'
// sensor models (estimate_sensor_noise), a noise-adaptive wavelet shrinkage of the luminance and a
// strongly smoothed chroma (the eye forgives blurred colour, not coloured speckle), the GT's clipped
// pixels and the pixels where light went missing (scene change, residual misregistration) filled from
// their neighbours instead of copied. Pure image code: templates_catalog.cpp windows and owns the result.
#pragma once
#include <opencv2/core.hpp>

#include "daemon/analysis/noise_model.h"

namespace flarerig::synth {

struct PairMotion {
  double dx = 0, dy = 0, rotation_deg = 0;  // flare relative to GT, about the frame centre (StaticCheckResult)
};

struct ExtractionOptions {
  double clip = 0.98;           // a pixel at or above this (any channel) is clipped
  double threshold_sigmas = 3;  // wavelet shrinkage: soft threshold at this many noise sigmas of each scale
  int scales = 5;               // a trous B3-spline scales (the coarsest residual is kept whole)
  double chroma_sigma_px = 4;   // Gaussian of the chroma ratios
  double missing_sigmas = 4;    // flare − GT below −this·sigma: light went missing, the pixel is left out
};

struct ExtractedFlare {
  cv::Mat added;          // CV_32FC3, GT coordinates: the denoised flare layer (>= 0)
  cv::Mat sigma;          // CV_32F: the per-pixel noise sigma of the raw luminance difference
  cv::Mat gt_clipped;     // CV_8U: GT pixels left out because the GT is clipped there (dilated)
  cv::Mat flare_clipped;  // CV_8U: flare pixels clipped where the GT is not (the template is cut there)
  cv::Mat missing;        // CV_8U: pixels where the flare frame is darker than noise allows (left out)
  SensorNoise gt_noise, flare_noise;
};

// The flare frame warped into the GT's coordinates (flare(R(p − c) + c + t), c the frame centre).
cv::Mat align_flare_to_gt(const cv::Mat& flare, const PairMotion& motion);

// Both frames linear BGR CV_32FC3 of one size, the flare frame not yet aligned.
ExtractedFlare extract_added_flare(const cv::Mat& gt, const cv::Mat& flare, const PairMotion& motion,
                                   const ExtractionOptions& options = {});

}  // namespace flarerig::synth
