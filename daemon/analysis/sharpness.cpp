// Variance of the Laplacian of the clipped, lightly smoothed luminance.
#include "daemon/analysis/sharpness.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace flarerig {

double laplacian_sharpness(const cv::Mat& linear) {
  if (linear.empty()) return 0;
  cv::Mat grey;
  if (linear.channels() == 3)
    cv::cvtColor(linear, grey, cv::COLOR_BGR2GRAY);
  else
    grey = linear;
  grey.convertTo(grey, CV_32F);
  double lo = 0, hi = 0;
  cv::minMaxLoc(grey, &lo, &hi);
  if (hi <= 0) return 0;
  // Same reduction for every view of a sequence (they share a size), so the ratio is comparable.
  const double scale = 1024.0 / std::max(grey.cols, grey.rows);
  if (scale < 1) cv::resize(grey, grey, cv::Size(), scale, scale, cv::INTER_AREA);
  // Clip at white (a source's glare is not detail) and smooth the sensor noise away: a night frame's
  // dark noise would otherwise dominate the Laplacian of a sharp and of a shaken frame alike.
  grey = cv::min(cv::max(grey, 0.0), 1.0);
  cv::GaussianBlur(grey, grey, cv::Size(), 1.0, 1.0, cv::BORDER_REFLECT);
  cv::Mat lap;
  cv::Laplacian(grey, lap, CV_32F, 1);
  cv::Scalar mean, sd;
  cv::meanStdDev(lap, mean, sd);
  return sd[0] * sd[0];
}

}  // namespace flarerig
