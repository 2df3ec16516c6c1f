// One block of the pooled alignment: its band-passed GT, gradients and noise, the flare crop it warps, and
// its share of the normal equations at a given motion (pooled_alignment.cpp sums the shares).
#pragma once
#include <opencv2/core.hpp>

#include "daemon/analysis/pooled_alignment.h"

namespace flarerig {

// The motion as the blocks use it: flare(W(x)) = alpha * GT(x), W(x) = R(theta)(x - c) + c + t.
struct BlockMotion {
  cv::Point2d t, centre;
  double theta = 0;
  double lever = 1;  // the rotation parameter is theta * lever (px at the lever arm): well-conditioned
};

// Noise gains of the band-pass: var(bp(noise)) = value_gain * var, var(d/dx bp(noise)) = gradient_gain * var.
struct BandGains {
  double value_gain = 1, gradient_gain = 0.5;
  int margin = 4;  // filter support, px
};
BandGains band_gains(const AlignmentBand& band);

struct BlockNormalEquations {
  cv::Matx33d h = cv::Matx33d::zeros();        // sum w J J^T (J from the noisy GT gradient)
  cv::Matx33d h_noise = cv::Matx33d::zeros();  // the part of h that is the GT gradient's noise
  cv::Vec3d score = cv::Vec3d(0, 0, 0);        // sum w J e
  double chi2 = 0;                             // sum w e^2
  // Band-passed structure energy of each frame (weighted, noise energy taken out): a block whose flare
  // frame holds much more structure than alpha^2 x the GT's carries flare streaks, not scene.
  double flare_energy = 0, gt_energy = 0;
  double alpha = 1;
  long long pixels = 0;
  bool ok = false;  // false: the warp left the flare crop (prepare again)
};

class BlockFit {
 public:
  // Reads the GT block (with the filter margin) and its mask; false when too little of it is usable.
  bool prepare_gt(const PooledAlignmentInput& in, cv::Rect rect, const BandGains& gains);
  // Reads the flare crop that the motion maps the block into (with slack for the iterations).
  void prepare_flare(const PooledAlignmentInput& in, const BlockMotion& m, const BandGains& gains);
  BlockNormalEquations accumulate(const PooledAlignmentInput& in, const BlockMotion& m, const BandGains& gains);
  // The raw-pixel Cramer-Rao information of the block (t_x, t_y, theta * lever), noise-corrected; known
  // after the first prepare_flare().
  const cv::Matx33d& crb_information() const { return crb_info_; }
  long long usable_pixels() const { return usable_; }

  cv::Rect rect;

 private:
  cv::Mat bp_, gx_, gy_, var_gt_, valid_;  // block-sized (CV_32F, valid CV_8U)
  cv::Mat raw_gx_, raw_gy_;                // the unfiltered GT gradient (for the bound; released after)
  cv::Mat dvx_, dvy_;                      // gradient of the band-passed GT noise variance (its self-noise term)
  cv::Mat var_fl_;                         // flare variance at the block's pixels (warped once)
  cv::Mat flare_bp_;                       // flare crop, band-passed
  cv::Point flare_origin_;
  cv::Matx33d crb_info_ = cv::Matx33d::zeros();
  bool crb_done_ = false;
  double alpha_ = 1;  // the block's contrast ratio, flare / GT
  long long usable_ = 0;
};

}  // namespace flarerig
