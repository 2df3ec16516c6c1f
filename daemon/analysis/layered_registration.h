// Per-layer registration of a near scene (issue #15 part 4): a camera translated along a slider sees a
// layer at depth Z move by -f t / Z px, so facades a few metres away and a skyline far away need a
// homography each. Sequential RANSAC on the feature matches (the dominant layer's homography first, then
// another on the matches it leaves, while one has >= min_inliers), then a per-pixel layer label: the
// layer whose warp of the view has the lowest local residual against the reference, a further layer only
// when clearly lower (flat regions and ties stay with the dominant layer). All at the reduced level
// register_view works on; it scales the answer back to full resolution.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/view_registration.h"

namespace flarerig {

struct ReducedLayer {
  cv::Matx33d view_to_reference = cv::Matx33d::eye();  // reduced-level pixel coordinates
  int inliers = 0;
  bool ecc_refined = false;
  double ecc = 0;
  double frame_fraction = 1;
};

struct ReducedLayers {
  std::vector<ReducedLayer> layers;  // [0] the dominant layer; a single entry: no further layer found
  cv::Mat labels;                    // CV_8U, the reduced reference's size; only with >= 2 layers
};

// `pv` -> `pr`: the distinctive matches (view, reference points); `dominant` and `dominant_inliers` the
// first RANSAC's answer on them. `ref_usable` / `view_usable` (CV_8U, 0 = glare of a light source):
// matches there are not used for further layers (a source and its glare move with their layer, but a
// ghost crossing one changes it), nor are those pixels used by ECC. A single layer comes back untouched
// (not refined) so the caller's one-homography path runs as without layers.
ReducedLayers fit_layers(const cv::Mat& ref_tone, const cv::Mat& view_tone, const std::vector<cv::Point2f>& pv,
                         const std::vector<cv::Point2f>& pr, const std::vector<unsigned char>& dominant_inliers,
                         const cv::Matx33d& dominant, const cv::Mat& ref_usable, const cv::Mat& view_usable,
                         const ViewRegistrationOptions& options);

// Per reference pixel, the index of the homography whose warp of the view is closest to the reference:
// |warped - reference| box-filtered over `layer_window_px`; layer j > 0 wins only below (1 - layer_margin)
// x the dominant layer's residual and below it by layer_noise_floor x the noise level (and below every
// earlier further layer's); a 5x5 median removes isolated labels. Outside a layer's warped frame its
// residual is the maximum (1).
cv::Mat label_layers(const cv::Mat& ref_tone, const cv::Mat& view_tone, const std::vector<cv::Matx33d>& homographies,
                     const ViewRegistrationOptions& options);

}  // namespace flarerig
