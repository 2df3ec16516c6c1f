// Black level and read noise from the darks, hot pixels from how often a pixel stands out in them, the
// photon transfer curve from the flat pairs, and a weighted line through it.
#include "daemon/engine/kinds/sensor/sensor_analysis.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

cv::Rect inner(cv::Size s, double border) {
  const int bx = static_cast<int>(s.width * border), by = static_cast<int>(s.height * border);
  return {bx, by, s.width - 2 * bx, s.height - 2 * by};
}

// Mean and variance of the pixels of `m` (any channels) where `keep` is set, over `roi`.
std::pair<double, double> masked_stats(const cv::Mat& m, const cv::Mat& keep, cv::Rect roi) {
  cv::Scalar mean, dev;
  cv::meanStdDev(m(roi), mean, dev, keep(roi));
  double mu = 0, var = 0;
  for (int c = 0; c < m.channels(); ++c) {
    mu += mean[c];
    var += dev[c] * dev[c];
  }
  return {mu / m.channels(), var / m.channels()};
}

// Pair differences of consecutive frames: the temporal variance per pixel, fixed pattern cancelled.
double pair_variance(const cv::Mat& a, const cv::Mat& b, const cv::Mat& keep, cv::Rect roi) {
  cv::Mat d = a - b;
  return masked_stats(d, keep, roi).second / 2;
}

// Least squares var = c + s * mean, weighted by 1 / var^2 (equal relative errors along the curve).
std::pair<double, double> fit_line(const std::vector<PtcPoint>& pts) {
  double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& p : pts) {
    if (!p.used) continue;
    const double w = 1.0 / (p.variance * p.variance);
    sw += w, sx += w * p.mean, sy += w * p.variance, sxx += w * p.mean * p.mean, sxy += w * p.mean * p.variance;
  }
  const double det = sw * sxx - sx * sx;
  if (sw == 0 || std::abs(det) < 1e-300) return {0, 0};
  const double s = (sw * sxy - sx * sy) / det;
  return {(sy - s * sx) / sw, s};
}

}  // namespace

nlohmann::json SensorCalibrationResult::to_json() const {
  nlohmann::json hot = nlohmann::json::array(), points = nlohmann::json::array();
  for (const auto& p : hot_pixels) hot.push_back({p.x, p.y});
  for (const auto& p : ptc)
    points.push_back({{"shutter_s", p.shutter_s}, {"mean", p.mean}, {"variance", p.variance}, {"used", p.used}});
  return {{"black_level", black_level},
          {"read_noise", read_noise},
          {"gain_e_per_unit", gain_e_per_unit},
          {"e_per_dn", e_per_dn},
          {"read_noise_e", read_noise_e},
          {"ptc_slope", ptc_slope},
          {"ptc_intercept", ptc_intercept},
          {"luminance_read_variance", luminance_read_variance},
          {"luminance_gain", luminance_gain},
          {"hot_pixels", hot},
          {"ptc", points}};
}

Result<SensorCalibrationResult> analyse_sensor_frames(const std::vector<cv::Mat>& darks,
                                                      const std::vector<FlatPair>& flats,
                                                      const SensorAnalysisOptions& o) {
  if (darks.size() < 2) return fail(ErrorCode::BadInput, "a sensor calibration needs at least 2 dark frames");
  if (flats.size() < 2)
    return fail(ErrorCode::BadInput, "a sensor calibration needs flat pairs at 2 exposures or more");
  const cv::Size size = darks.front().size();
  for (const auto& d : darks)
    if (d.size() != size || d.type() != darks.front().type())
      return fail(ErrorCode::BadInput, "the dark frames differ in size or type");
  for (const auto& f : flats)
    if (f.a.size() != size || f.b.size() != size || f.a.type() != darks.front().type() || f.b.type() != f.a.type())
      return fail(ErrorCode::BadInput, "a flat frame differs from the darks in size or type");
  const cv::Rect roi = inner(size, o.border_fraction);
  SensorCalibrationResult r;

  // Black level, then the read noise from dark pairs with every pixel kept, then the hot pixels, then
  // the read noise again without them.
  cv::Mat sum = cv::Mat::zeros(size, darks.front().type());
  for (const auto& d : darks) sum += d;
  cv::Mat mean_dark = sum / static_cast<double>(darks.size());
  {
    cv::Mat flat = mean_dark(roi).clone().reshape(1, 1);
    std::vector<float> v(flat.begin<float>(), flat.end<float>());
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    r.black_level = v[v.size() / 2];
  }
  cv::Mat all(size, CV_8U, cv::Scalar(255));
  auto dark_read_variance = [&](const cv::Mat& keep) {
    double var = 0;
    int pairs = 0;
    for (size_t i = 0; i + 1 < darks.size(); i += 2, ++pairs) var += pair_variance(darks[i], darks[i + 1], keep, roi);
    return var / pairs;
  };
  const double sigma0 = std::sqrt(dark_read_variance(all));
  if (!(sigma0 > 0))
    return fail(ErrorCode::BadInput,
                "two dark frames of a pair are identical: the camera handed the same frame over twice");
  cv::Mat high_count = cv::Mat::zeros(size, CV_32F);
  for (const auto& d : darks) {
    cv::Mat channel_max;
    if (d.channels() == 1) {
      channel_max = d;
    } else {
      std::vector<cv::Mat> ch;
      cv::split(d, ch);
      channel_max = ch[0];
      for (size_t c = 1; c < ch.size(); ++c) channel_max = cv::max(channel_max, ch[c]);
    }
    cv::Mat high = channel_max > r.black_level + o.hot_sigma * sigma0;
    cv::add(high_count, 1.0, high_count, high);
  }
  cv::Mat hot = high_count >= o.hot_fraction * static_cast<double>(darks.size());
  cv::findNonZero(hot, r.hot_pixels);
  cv::Mat keep;
  cv::dilate(hot, keep, cv::Mat());  // a hot pixel's neighbours are left out too (a demosaic spreads it)
  cv::bitwise_not(keep, keep);
  const double read_var = dark_read_variance(keep);
  r.read_noise = std::sqrt(read_var);

  // The photon transfer curve: per exposure, the pair's mean above black and its temporal variance.
  for (const auto& f : flats) {
    PtcPoint p;
    p.shutter_s = f.shutter_s;
    double amax = 0, bmax = 0;
    cv::minMaxLoc(f.a(roi).reshape(1), nullptr, &amax);
    cv::minMaxLoc(f.b(roi).reshape(1), nullptr, &bmax);
    cv::Mat avg = (f.a + f.b) / 2;
    p.mean = masked_stats(avg, keep, roi).first - r.black_level;
    p.variance = pair_variance(f.a, f.b, keep, roi);
    p.used = std::max(amax, bmax) < o.clip && p.mean > 3 * r.read_noise && p.variance > 0;
    r.ptc.push_back(p);
  }
  if (std::count_if(r.ptc.begin(), r.ptc.end(), [](const PtcPoint& p) { return p.used; }) < 2)
    return fail(ErrorCode::BadInput,
                "fewer than 2 flat exposures are neither clipped nor too dark: light the panel so that the flats "
                "sit between a few percent and 90 % of white");
  std::tie(r.ptc_intercept, r.ptc_slope) = fit_line(r.ptc);
  if (r.ptc_slope <= 0) return fail(ErrorCode::BadInput, "the flats' variance does not grow with their signal");
  r.gain_e_per_unit = 1.0 / r.ptc_slope;
  r.e_per_dn = r.gain_e_per_unit / (std::ldexp(1.0, o.bit_depth) - 1.0);
  r.read_noise_e = r.read_noise * r.gain_e_per_unit;

  // Luminance, the static check's plane: the same two measurements on to_luminance() of every frame.
  if (darks.front().channels() == 1) {
    r.luminance_read_variance = read_var;
    r.luminance_gain = r.ptc_slope;
  } else {
    double lv = 0;
    int pairs = 0;
    for (size_t i = 0; i + 1 < darks.size(); i += 2, ++pairs)
      lv += pair_variance(to_luminance(darks[i]), to_luminance(darks[i + 1]), keep, roi);
    r.luminance_read_variance = lv / pairs;
    std::vector<PtcPoint> lum;
    for (size_t i = 0; i < flats.size(); ++i) {
      PtcPoint p = r.ptc[i];
      if (!p.used) continue;
      const cv::Mat la = to_luminance(flats[i].a), lb = to_luminance(flats[i].b);
      p.mean = masked_stats((la + lb) / 2, keep, roi).first - r.black_level;
      p.variance = pair_variance(la, lb, keep, roi);
      lum.push_back(p);
    }
    r.luminance_gain = fit_line(lum).second;
  }
  return r;
}

}  // namespace flarerig
