// The camera motion the static check measured (translation + small rotation) with its standard errors.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct MotionFit {
  double tx = 0, ty = 0, theta = 0;  // theta in radians, about the frame centre
  double residual = 0;               // RMS of the blocks' own shifts about the fit, px
  int inliers = 0;                   // blocks that carry the fit
  // Standard errors (pooled_alignment.h: the blocks' cluster-robust sandwich, never below the Cramer-Rao
  // bound); +inf when the pixels do not determine the motion.
  double sigma_tx = 0, sigma_ty = 0, sigma_theta = 0;
  double sigma_translation = 0;  // sqrt of the larger eigenvalue of the (tx, ty) covariance
};

}  // namespace flarerig
