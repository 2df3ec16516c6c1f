// Registration of one view of a multi-view sequence to the reference view: a homography (a distant scene
// seen from a translated camera), found by ORB feature matching + RANSAC on the tone-mapped luminance
// and refined by ECC (OpenCV findTransformECC) with the light sources' glare masked out. With
// `max_layers` > 1 a scene with near layers (parallax on a slider) gets a homography per depth layer and
// a per-pixel layer label (layered_registration.h); a scene where one homography explains the matches
// is registered exactly as with `max_layers` = 1.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct ViewRegistrationOptions {
  int max_side = 2048;     // features and ECC run on a copy reduced to this long side
  int features = 5000;     // ORB keypoints per view
  int min_inliers = 25;    // fewer RANSAC inliers than this: the registration failed
  double ransac_px = 2.0;  // RANSAC reprojection threshold (reduced level)
  bool refine_ecc = true;  // refine the feature homography by ECC
  int ecc_iterations = 60;
  // Up to this many depth layers, each its own homography (sequential RANSAC on the matches the earlier
  // layers leave). 1: one homography, right for a distant scene. kAutoLayers: what `--layers auto` uses.
  int max_layers = 1;
  static constexpr int kAutoLayers = 3;
  double min_layer_fraction = 0.02;  // a further layer that wins less of the frame than this is dropped
  int layer_window_px = 7;           // the box over which a layer's residual is compared (reduced level)
  double layer_margin = 0.2;  // a further layer wins a pixel only with a residual this much below the dominant one's
  double layer_noise_floor =
      0.5;  // ... and below it by this x the noise level (the dominant residual's lower quartile)
};

// One depth layer of a view registered per layer.
struct RegistrationLayer {
  cv::Matx33d view_to_reference = cv::Matx33d::eye();  // full-resolution pixel coordinates
  int inliers = 0;                                     // feature matches of this layer's RANSAC
  bool ecc_refined = false;                            // refined by ECC on the pixels labelled with it
  double frame_fraction = 0;                           // of the reference frame labelled with this layer
  cv::Point2d centre_shift;  // where the view's centre would land by this layer's homography, minus the centre, px
};

struct ViewRegistration {
  cv::Matx33d view_to_reference = cv::Matx33d::eye();  // full-resolution pixel coordinates
  int inliers = 0;                                     // feature matches that agree with the homography
  double ecc = 0;            // ECC correlation coefficient at convergence (0 when not refined)
  bool ecc_refined = false;  // false: the feature homography is the answer (ECC did not converge)
  cv::Point2d centre_shift;  // where the view's centre lands in the reference, minus the centre, px
  // Registered per layer: >= 2 layers, [0] the dominant one (the fields above are its); each reference
  // pixel q shows the view at layers[labels(q)]^-1 q. Empty: the one homography above everywhere.
  std::vector<RegistrationLayer> layers;
  cv::Mat labels;  // CV_8U, the reference's size: the layer index per pixel (with layers only)
  int layer_count() const { return layers.empty() ? 1 : static_cast<int>(layers.size()); }
};

// Linear luminance (1.0 = white) -> the 8-bit / float tone-mapped image registration works on (square
// root: night frames keep their dark structure, sources do not dominate).
cv::Mat registration_image(const cv::Mat& luminance, double scale);

// `view_name` only names the view in error messages.
Result<ViewRegistration> register_view(const cv::Mat& reference_luminance, const cv::Mat& view_luminance,
                                       const std::string& view_name, const ViewRegistrationOptions& options = {});

// The view in the reference's coordinates (`size`): warped by its homography (exactly
// cv::warpPerspective with one), or per layer — every pixel by the homography of its layer label.
// BORDER_CONSTANT (0) outside the view.
cv::Mat warp_to_reference(const cv::Mat& view, const ViewRegistration& registration, cv::Size size, int interpolation);

// A reference pixel's position in the view (by the layer labelled there).
cv::Point2d reference_to_view(const ViewRegistration& registration, cv::Point2d reference_px);

}  // namespace flarerig
