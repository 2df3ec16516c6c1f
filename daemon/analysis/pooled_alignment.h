// Camera motion from every usable pixel: weighted Gauss-Newton of translation + rotation over all unmasked
// pixels of a band-passed pair, each pixel weighted by its noise variance, in blocks that are also the
// robustness check (a block that disagrees gets no weight) and the clusters of an honest covariance.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/noise_model.h"

namespace flarerig {

// The band the fit reads: Gaussian pre-smoothing (0: none) minus a blur of highpass_sigma (smooth glare
// and haze carry no gradient).
struct AlignmentBand {
  double smooth_sigma = 0;
  double highpass_sigma = 1.5;
};

struct PooledAlignmentInput {
  cv::Mat gt, flare;  // linear, CV_32FC1 or CV_32FC3 (BGR), same size
  cv::Mat ignore;     // CV_8U, GT coordinates at 1 / ignore_factor: pixels the fit may not use
  int ignore_factor = 1;
  SensorNoise gt_noise, flare_noise;  // per-pixel variance of each frame (image units)
  AlignmentBand band;
  cv::Point2d start{0, 0};  // flare relative to GT at the frame centre, px
  double start_theta = 0;   // rad, about the frame centre
  bool with_rotation = true;
  int block = 64;            // px; blocks are the clusters of the covariance and the robustness units
  long long max_pixels = 0;  // 0: every block; else the most textured blocks up to this many pixels
  int max_iterations = 12;
  double max_travel_px = 4;  // farther from `start` than this: the fit diverged (invalid)
};

struct AlignmentBlock {
  cv::Rect rect;               // GT pixel coordinates
  cv::Point2d shift;           // the block's own translation (flare relative to GT), px
  double robust_weight = 0;    // 1: agrees with the fit; 0: an outlier (ghost, moving object, bent region)
  double signal_fraction = 0;  // of the block's gradient energy that is signal, not noise (0..1)
};

struct PooledAlignment {
  bool valid = false;
  double tx = 0, ty = 0, theta = 0;  // theta rad about the frame centre
  // Standard errors: the cluster-robust (blocks) sandwich covariance of the fit, never below the
  // Cramer-Rao bound of the same pixels; +inf when the pixels do not determine the motion.
  double sigma_tx = 0, sigma_ty = 0, sigma_theta = 0, sigma_translation = 0;
  // The Cramer-Rao bound of the frame (DESIGN.md, "Static check"): 1 / sqrt(sum w (dI/dx)^2) over the
  // usable pixels, w = 1 / (var_GT + var_flare) from the noise models, dI/dx the GT's gradient with its
  // noise energy subtracted (an estimate of the noiseless gradient).
  double crb_tx = 0, crb_ty = 0, crb_theta = 0, crb_translation = 0;
  double chi2_per_pixel = 0;   // weighted residual energy per pixel (1 when the noise model explains it)
  double signal_fraction = 0;  // median over used blocks
  int blocks_used = 0, blocks_total = 0, iterations = 0;
  bool noise_limited = false;  // invalid because the band's structure is no stronger than its noise
  bool converged = false;      // the last step was below 1e-3 px (a fifteenth of the model floor)
  long long pixels_used = 0;
  std::vector<AlignmentBlock> blocks;
};

PooledAlignment align_pooled(const PooledAlignmentInput& input);

}  // namespace flarerig
