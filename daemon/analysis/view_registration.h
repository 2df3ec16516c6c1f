// Registration of one view of a multi-view sequence to the reference view: a homography (a distant scene
// seen from a translated camera), found by ORB feature matching + RANSAC on the tone-mapped luminance
// and refined by ECC (OpenCV findTransformECC) with the light sources' glare masked out.
#pragma once
#include <string>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct ViewRegistrationOptions {
  int max_side = 2048;         // features and ECC run on a copy reduced to this long side
  int features = 5000;         // ORB keypoints per view
  int min_inliers = 25;        // fewer RANSAC inliers than this: the registration failed
  double ransac_px = 2.0;      // RANSAC reprojection threshold (reduced level)
  bool refine_ecc = true;      // refine the feature homography by ECC
  int ecc_iterations = 60;
};

struct ViewRegistration {
  cv::Matx33d view_to_reference = cv::Matx33d::eye();  // full-resolution pixel coordinates
  int inliers = 0;            // feature matches that agree with the homography
  double ecc = 0;             // ECC correlation coefficient at convergence (0 when not refined)
  bool ecc_refined = false;   // false: the feature homography is the answer (ECC did not converge)
  cv::Point2d centre_shift;   // where the view's centre lands in the reference, minus the centre, px
};

// Linear luminance (1.0 = white) -> the 8-bit / float tone-mapped image registration works on (square
// root: night frames keep their dark structure, sources do not dominate).
cv::Mat registration_image(const cv::Mat& luminance, double scale);

// `view_name` only names the view in error messages.
Result<ViewRegistration> register_view(const cv::Mat& reference_luminance, const cv::Mat& view_luminance, const std::string& view_name,
                                       const ViewRegistrationOptions& options = {});

}  // namespace flarerig
