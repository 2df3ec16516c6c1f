// One pass over a full-resolution frame: its luminance averaged and maximised over factor x factor blocks.
#pragma once
#include <opencv2/core.hpp>

namespace flarerig {

struct ReducedLevel {
  int factor = 1;
  cv::Mat mean;  // CV_32FC1 block-mean luminance (cols / factor x rows / factor)
  cv::Mat max;   // CV_32FC1 block-max luminance (clipping survives the reduction)
};

// `image` linear CV_32FC1 or CV_32FC3 (BGR); factor 1 returns the luminance itself in both.
ReducedLevel reduce_level(const cv::Mat& image, int factor);

// Full-resolution luminance of one window of `image` (the tiles are the only full-resolution work).
cv::Mat luminance_window(const cv::Mat& image, cv::Rect window);

}  // namespace flarerig
