// Thresholding + connected components; thresholds are relative so exposure does not matter.
#include "daemon/analysis/light_sources.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

double median_of_sample(const cv::Mat& img) {
  std::vector<float> values;
  const int step = std::max<int>(1, static_cast<int>(img.total() / 200000));
  const float* p = img.ptr<float>();
  for (size_t i = 0; i < img.total(); i += step) values.push_back(p[i]);
  if (values.empty()) return 0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

}  // namespace

std::vector<LightSource> detect_light_sources(const cv::Mat& lum, const LightSourceOptions& o) {
  std::vector<LightSource> out;
  double max_value = 0;
  cv::minMaxLoc(lum, nullptr, &max_value);
  if (!(max_value > 0)) return out;
  const double median = median_of_sample(lum);
  // Far above the sky, but never above 90 % of the frame maximum (a clipped frame's sources are at the max).
  const double threshold =
      std::max(1e-6, std::clamp(o.min_background_ratio * median, o.min_relative_level * max_value, 0.9 * max_value));
  cv::Mat above = lum > threshold;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(above, labels, stats, centroids, 8, CV_32S);
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < o.min_area_px) continue;
    cv::Rect r(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
               stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    double sx = 0, sy = 0, sw = 0, peak = 0;
    for (int y = r.y; y < r.y + r.height; ++y) {
      const int* l = labels.ptr<int>(y);
      const float* v = lum.ptr<float>(y);
      for (int x = r.x; x < r.x + r.width; ++x) {
        if (l[x] != i) continue;
        const double w = v[x] - threshold;  // weight above threshold: robust to the halo
        sx += w * x;
        sy += w * y;
        sw += w;
        peak = std::max(peak, static_cast<double>(v[x]));
      }
    }
    LightSource s;
    s.x_px = sw > 0 ? sx / sw : centroids.at<double>(i, 0);
    s.y_px = sw > 0 ? sy / sw : centroids.at<double>(i, 1);
    s.area_px = area;
    s.peak = peak;
    s.saturated = peak >= o.saturation_level;
    s.bounds = r;
    out.push_back(s);
  }
  std::sort(out.begin(), out.end(),
            [](const LightSource& a, const LightSource& b) { return a.area_px * a.peak > b.area_px * b.peak; });
  if (static_cast<int>(out.size()) > o.max_sources) out.resize(o.max_sources);
  return out;
}

cv::Mat saturation_mask(const cv::Mat& lum, double level, int margin_px) {
  cv::Mat mask = lum >= level;
  if (margin_px > 0 && cv::countNonZero(mask) > 0) {
    cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin_px + 1, 2 * margin_px + 1));
    cv::dilate(mask, mask, k);
  }
  return mask;
}

cv::Mat flare_region_mask(cv::Size size, const std::vector<LightSource>& sources, double base_radius_px,
                          double size_factor) {
  cv::Mat mask(size, CV_8U, cv::Scalar(0));
  for (const auto& s : sources) {
    const double r = base_radius_px + size_factor * std::sqrt(s.area_px);
    cv::circle(mask, cv::Point(static_cast<int>(std::lround(s.x_px)), static_cast<int>(std::lround(s.y_px))),
               static_cast<int>(std::lround(r)), cv::Scalar(255), cv::FILLED);
  }
  return mask;
}

}  // namespace flarerig
