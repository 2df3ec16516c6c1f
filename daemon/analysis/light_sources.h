// Light-source detection: bright compact blobs (lamps, windows) with centroid, size and saturation,
// and the flare region around them that the static check must not read as motion or scene change.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct LightSource {
  double x_px = 0, y_px = 0;
  double area_px = 0;      // pixels above the detection threshold
  double peak = 0;         // brightest value (1.0 = white level)
  bool saturated = false;  // the core is clipped
  cv::Rect bounds;
};

struct LightSourceOptions {
  double saturation_level = 0.98;    // fraction of the white level counted as clipped
  double min_relative_level = 0.25;  // threshold relative to the frame maximum...
  double min_background_ratio = 30;  // ...and at least this many times the median (the sky)
  int min_area_px = 2;
  int max_sources = 256;
};

// `luminance` is linear CV_32FC1 with 1.0 = white level.
std::vector<LightSource> detect_light_sources(const cv::Mat& luminance, const LightSourceOptions& options = {});

// Pixels clipped at the white level, dilated by `margin_px` (CV_8U, 255 = clipped or near it).
cv::Mat saturation_mask(const cv::Mat& luminance, double level, int margin_px);

// Discs around each source where flare (glare, streaks) is expected: radius grows with the source's size.
cv::Mat flare_region_mask(cv::Size size, const std::vector<LightSource>& sources, double base_radius_px,
                          double size_factor);

}  // namespace flarerig
