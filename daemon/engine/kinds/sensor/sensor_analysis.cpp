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

Result<SensorCalibrationResult> analyse_sensor_frames(const SensorFrames& in, const SensorAnalysisOptions& o) {
  if (in.darks < 2) return fail(ErrorCode::BadInput, "a sensor calibration needs at least 2 dark frames");
  if (in.flat_shutter_s.size() < 2)
    return fail(ErrorCode::BadInput, "a sensor calibration needs flat pairs at 2 exposures or more");
  auto first = in.dark(0);
  if (!first) return std::unexpected(first.error());
  const cv::Size size = first->size();
  const int type = first->type();
  auto load_dark = [&](int i) -> Result<cv::Mat> {
    auto m = i == 0 && !first->empty() ? Result<cv::Mat>(*first) : in.dark(i);
    if (m && (m->size() != size || m->type() != type))
      return fail(ErrorCode::BadInput, "the dark frames differ in size or type");
    return m;
  };
  const cv::Rect roi = inner(size, o.border_fraction);
  SensorCalibrationResult r;
  const cv::Mat all(size, CV_8U, cv::Scalar(255));

  // Pass 1 over the darks, a pair at a time: their sum (the black level) and the pair variances with
  // every pixel kept (the read noise that finds the hot pixels).
  cv::Mat sum = cv::Mat::zeros(size, type);
  double var_all = 0;
  int pairs = 0;
  for (int i = 0; i < in.darks; i += 2) {
    auto a = load_dark(i);
    if (!a) return std::unexpected(a.error());
    sum += *a;
    if (i + 1 >= in.darks) break;
    auto b = load_dark(i + 1);
    if (!b) return std::unexpected(b.error());
    sum += *b;
    var_all += pair_variance(*a, *b, all, roi);
    ++pairs;
  }
  *first = cv::Mat();  // dark 0 is read again from here on
  const cv::Mat mean_dark = sum / static_cast<double>(in.darks);
  {
    cv::Mat flat = mean_dark(roi).clone().reshape(1, 1);
    std::vector<float> v(flat.begin<float>(), flat.end<float>());
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    r.black_level = v[v.size() / 2];
    const auto zeros = std::count_if(v.begin(), v.end(), [](float x) { return x <= 0.0f; });
    const double sigma = std::sqrt(var_all / pairs);
    // Darks clipped at zero (the camera or the RAW developer subtracted the black level) have half their
    // noise cut off: the read noise would come out ~0.6 of the truth and the hot-pixel line too low.
    if (sigma > 0 && (r.black_level < 3 * sigma || static_cast<double>(zeros) > 0.01 * static_cast<double>(v.size())))
      return fail(ErrorCode::BadInput,
                  "the darks are clipped at zero (black level " + std::to_string(r.black_level) + ", read noise " +
                      std::to_string(sigma) +
                      "): their noise is cut in half, so the read noise would be biased low; shoot the darks "
                      "with the sensor's pedestal kept (RAW without black subtraction)");
  }
  const double sigma0 = std::sqrt(var_all / pairs);
  if (!(sigma0 > 0))
    return fail(ErrorCode::BadInput,
                "two dark frames of a pair are identical: the camera handed the same frame over twice");

  // Pass 2: how often each pixel stands out; hot when it does in most darks.
  cv::Mat high_count = cv::Mat::zeros(size, CV_32F);
  for (int i = 0; i < in.darks; ++i) {
    auto d = load_dark(i);
    if (!d) return std::unexpected(d.error());
    cv::Mat channel_max = d->reshape(1, d->rows * d->cols);
    cv::reduce(channel_max, channel_max, 1, cv::REDUCE_MAX);
    channel_max = channel_max.reshape(1, d->rows);
    cv::Mat high = channel_max > r.black_level + o.hot_sigma * sigma0;
    cv::add(high_count, 1.0, high_count, high);
  }
  cv::Mat hot = high_count >= o.hot_fraction * static_cast<double>(in.darks);
  cv::findNonZero(hot, r.hot_pixels);
  cv::Mat keep;
  cv::dilate(hot, keep, cv::Mat());  // a hot pixel's neighbours are left out too (a demosaic spreads it)
  cv::bitwise_not(keep, keep);

  // Pass 3: the read noise without them, per channel and in luminance (the static check's plane).
  const bool colour = CV_MAT_CN(type) > 1;
  double read_var = 0, lum_read_var = 0;
  for (int i = 0; i + 1 < in.darks; i += 2) {
    auto a = load_dark(i);
    if (!a) return std::unexpected(a.error());
    auto b = load_dark(i + 1);
    if (!b) return std::unexpected(b.error());
    read_var += pair_variance(*a, *b, keep, roi);
    if (colour) lum_read_var += pair_variance(to_luminance(*a), to_luminance(*b), keep, roi);
  }
  read_var /= pairs;
  r.read_noise = std::sqrt(read_var);
  r.luminance_read_variance = colour ? lum_read_var / pairs : read_var;

  // The photon transfer curve: per exposure, the pair's mean above black and its temporal variance. A rung
  // is clipped when more than a small fraction of its kept pixels reach the clip level.
  std::vector<PtcPoint> lum;
  const double kept_pixels = static_cast<double>(cv::countNonZero(keep(roi)));
  for (size_t j = 0; j < in.flat_shutter_s.size(); ++j) {
    auto a = in.flat(static_cast<int>(j), 0);
    if (!a) return std::unexpected(a.error());
    auto b = in.flat(static_cast<int>(j), 1);
    if (!b) return std::unexpected(b.error());
    if (a->size() != size || b->size() != size || a->type() != type || b->type() != type)
      return fail(ErrorCode::BadInput, "a flat frame differs from the darks in size or type");
    PtcPoint p;
    p.shutter_s = in.flat_shutter_s[j];
    double clipped = 0;
    for (const cv::Mat* f : {&*a, &*b}) {
      cv::Mat channel_max = f->reshape(1, f->rows * f->cols);
      cv::reduce(channel_max, channel_max, 1, cv::REDUCE_MAX);
      channel_max = channel_max.reshape(1, f->rows);
      cv::Mat at_clip = (channel_max(roi) >= o.clip) & keep(roi);
      clipped = std::max(clipped, cv::countNonZero(at_clip) / std::max(1.0, kept_pixels));
    }
    const cv::Mat avg = (*a + *b) / 2;
    p.mean = masked_stats(avg, keep, roi).first - r.black_level;
    p.variance = pair_variance(*a, *b, keep, roi);
    p.used = clipped <= o.clipped_fraction && p.mean > 3 * r.read_noise && p.variance > 0;
    r.ptc.push_back(p);
    if (colour && p.used) {
      const cv::Mat la = to_luminance(*a), lb = to_luminance(*b);
      PtcPoint q = p;
      q.mean = masked_stats((la + lb) / 2, keep, roi).first - r.black_level;
      q.variance = pair_variance(la, lb, keep, roi);
      lum.push_back(q);
    }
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
  r.luminance_gain = colour ? fit_line(lum).second : r.ptc_slope;
  if (!(r.luminance_gain > 0))
    return fail(ErrorCode::BadInput, "the flats' luminance variance does not grow with their signal");
  return r;
}

}  // namespace flarerig
