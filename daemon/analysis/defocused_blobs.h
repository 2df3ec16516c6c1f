// Defocused blobs in a frame: bright, smooth spots off the light sources (reflective ghosts, bokeh). They
// are in the GT and the flare frame alike, but a ghost moves *against* the scene when the camera moves
// (DESIGN.md, reflective flare), so the static check must not read the camera's motion from them.
#pragma once
#include <opencv2/core.hpp>

namespace flarerig {

struct DefocusedBlobOptions {
  double min_contrast_sigma = 5;  // the blob's band-pass response above its noise, in standard deviations
  double max_sharpness = 0.03;    // fine-band energy over blob-band energy: a lit window is sharp, a ghost is not
  int grow_px = 3;                // margin around each blob (its soft edge)
  double max_fraction = 0.3;      // of the frame at most: the smoothest blobs first
};

// `luminance`: one reduced level (CV_32FC1, linear); `ignore`: pixels already left out (CV_8U), e.g. the
// light sources and clipping. Returns CV_8U, 255 on the blobs (grown).
cv::Mat defocused_blob_mask(const cv::Mat& luminance, const cv::Mat& ignore, const DefocusedBlobOptions& options = {});

}  // namespace flarerig
