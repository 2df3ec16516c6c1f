// Per-pixel robust estimate over a stack of registered images (median or trimmed mean of the values a
// pixel's usable images give), with the count of images that contributed.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct RobustStackOptions {
  bool trimmed_mean = false;    // false: median (the mean of the two middle values for an even count)
  double trim_fraction = 0.25;  // trimmed mean: floor(fraction x n) values dropped at each end
};

struct RobustStack {
  cv::Mat estimate;  // CV_32FCn like the images; where no image is usable: `fallback`'s pixel
  cv::Mat support;   // CV_8U, number of usable images at the pixel (saturates at 255)
};

// `images`: CV_32FC1/CV_32FC3, one size; `usable[i]`: CV_8U, non-zero where images[i] counts;
// `fallback`: what a pixel with no usable image keeps.
RobustStack robust_stack(const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& usable,
                         const cv::Mat& fallback, const RobustStackOptions& options = {});

}  // namespace flarerig
