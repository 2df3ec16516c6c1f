// Robust fit of camera motion (translation + small rotation) to tile shifts, with its standard errors.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct TileShift {
  cv::Point2d centre;  // GT pixel coordinates
  cv::Point2d shift;
  double weight;       // relative precision (correlation SNR p / (1 - p)): variance ~ 1 / weight
};

struct MotionFit {
  double tx = 0, ty = 0, theta = 0;  // theta in radians, about the frame centre
  double residual = 0;               // weighted RMS of tile shifts about the fit, px
  int inliers = 0;
  std::vector<bool> inlier;          // per tile: counted in `inliers`
  // Statistical standard errors from the tiles' scatter about the fit and their relative precisions
  // (weighted least squares covariance, Student-t widened for few tiles); +inf when under-determined.
  double sigma_tx = 0, sigma_ty = 0, sigma_theta = 0;
  double sigma_translation = 0;      // sqrt of the larger eigenvalue of the (tx, ty) covariance
};

// Iteratively reweighted least squares with Tukey's biweight on precision-normalised residuals, started
// from the median shift. Tiles that disagree for physical reasons (ghosts move against the scene, a car
// moves on its own, an oil film bends one region) get zero weight, not a share of the answer.
MotionFit fit_motion(const std::vector<TileShift>& tiles, cv::Point2d centre, bool with_rotation);

}  // namespace flarerig
