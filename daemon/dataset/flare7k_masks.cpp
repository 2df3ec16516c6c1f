// Light source / glare / streak masks of a pair in Flare7K's colour code (flare7k_masks.h).
#include "daemon/dataset/flare7k_masks.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "daemon/dataset/pair_metrics.h"
#include "drivers/core/image_io.h"

namespace flarerig::flare7k {

cv::Mat streak_mask(const cv::Mat& gt, const cv::Mat& fl, const cv::Mat& sources_mask,
                    const std::vector<LightSource>& sources, const StreakOptions& o) {
  cv::Mat out(gt.size(), CV_8U, cv::Scalar(0));
  if (sources.empty()) return out;
  cv::Mat g, f;
  cv::GaussianBlur(gt, g, cv::Size(), o.blur_sigma_px);
  cv::GaussianBlur(fl, f, cv::Size(), o.blur_sigma_px);
  const cv::Mat added = cv::max(f - g, 0.0);
  // Nearest source and ring of every pixel; the ring medians over each source's Voronoi cell.
  cv::Mat nearest(gt.size(), CV_32S), ring(gt.size(), CV_32S);
  const int max_r = static_cast<int>(std::ceil(std::hypot(gt.cols, gt.rows))) + 1;
  std::vector<std::vector<float>> rings(sources.size() * static_cast<size_t>(max_r));  // [source * max_r + r]
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      int best = 0;
      double best_d = 1e300;
      for (size_t i = 0; i < sources.size(); ++i) {
        const double d = std::hypot(x - sources[i].x_px, y - sources[i].y_px);
        if (d < best_d) {
          best_d = d;
          best = static_cast<int>(i);
        }
      }
      const int r = static_cast<int>(std::lround(best_d));
      nearest.at<int>(y, x) = best;
      ring.at<int>(y, x) = r;
      rings[static_cast<size_t>(best * max_r + r)].push_back(added.at<float>(y, x));
    }
  std::vector<float> median(rings.size(), 0.0f);
  for (size_t k = 0; k < rings.size(); ++k) {
    auto& v = rings[k];
    if (v.empty()) continue;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    median[k] = v[v.size() / 2];
  }
  cv::Mat candidate(gt.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float a = added.at<float>(y, x);
      if (sources_mask.at<uchar>(y, x) || !(a > 0.1f * g.at<float>(y, x) + o.floor)) continue;
      const float m = median[static_cast<size_t>(nearest.at<int>(y, x) * max_r + ring.at<int>(y, x))];
      if (a > o.ring_factor * m + o.floor) candidate.at<uchar>(y, x) = 255;
    }
  // Keep the components that are radial lines.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(candidate, labels, stats, centroids, 8, CV_32S);
  const double cos_max = std::cos(o.max_angle_deg * CV_PI / 180.0);
  for (int c = 1; c < n; ++c) {
    if (stats.at<int>(c, cv::CC_STAT_AREA) < o.min_area_px) continue;
    const cv::Rect box(stats.at<int>(c, cv::CC_STAT_LEFT), stats.at<int>(c, cv::CC_STAT_TOP),
                       stats.at<int>(c, cv::CC_STAT_WIDTH), stats.at<int>(c, cv::CC_STAT_HEIGHT));
    const cv::Mat component = labels(box) == c;
    const cv::Moments m = cv::moments(component, true);
    const double mu20 = m.mu20 / m.m00, mu02 = m.mu02 / m.m00, mu11 = m.mu11 / m.m00;
    const double common = std::sqrt(std::max(0.0, (mu20 - mu02) * (mu20 - mu02) / 4 + mu11 * mu11));
    const double major = (mu20 + mu02) / 2 + common,
                 minor = std::max((mu20 + mu02) / 2 - common, 1.0 / 12);  // a 1 px wide line: 1/12
    if (std::sqrt(major / minor) < o.min_elongation) continue;
    const double theta = 0.5 * std::atan2(2 * mu11, mu20 - mu02);
    const cv::Point2d centre(centroids.at<double>(c, 0), centroids.at<double>(c, 1));
    const LightSource& s =
        sources[static_cast<size_t>(nearest.at<int>(static_cast<int>(centre.y), static_cast<int>(centre.x)))];
    const cv::Point2d radial = centre - cv::Point2d(s.x_px, s.y_px);
    const double len = std::hypot(radial.x, radial.y);
    if (len < 1e-9) continue;
    if (std::abs(std::cos(theta) * radial.x + std::sin(theta) * radial.y) / len < cos_max) continue;
    out(box).setTo(255, component);
  }
  return out;
}

PairMaskSet pair_mask_set(const cv::Mat& gt_linear, const cv::Mat& flare_linear) {
  const cv::Mat gt = gt_linear.channels() == 1 ? gt_linear : to_luminance(gt_linear);
  const cv::Mat fl = flare_linear.channels() == 1 ? flare_linear : to_luminance(flare_linear);
  const PairMasks pm = pair_masks(gt, fl);
  PairMaskSet m;
  m.sources = pm.sources;
  m.streak = streak_mask(gt, fl, pm.sources, detect_light_sources(gt)) & ~m.sources;
  m.glare = pm.glare & ~m.streak & ~m.sources;
  m.colour = cv::Mat(gt.size(), CV_8UC3, cv::Scalar::all(0));
  m.colour.setTo(kGlareBgr, m.glare);
  m.colour.setTo(kStreakBgr, m.streak);
  m.colour.setTo(kLightSourceBgr, m.sources);
  return m;
}

}  // namespace flarerig::flare7k
