// Noise-aware flare − GT (template_extraction.h).
#include "daemon/synth/template_extraction.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace flarerig::synth {
namespace {

cv::Mat luminance_of(const cv::Mat& bgr) {
  cv::Mat y;
  cv::transform(bgr, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  return y;
}

cv::Mat any_channel_at_least(const cv::Mat& bgr, double level) {
  std::vector<cv::Mat> c;
  cv::split(bgr, c);
  cv::Mat m = c[0] >= level;
  for (size_t i = 1; i < c.size(); ++i) m |= c[i] >= level;
  return m;
}

cv::Mat dilated(const cv::Mat& mask, int radius) {
  cv::Mat out;
  cv::dilate(mask, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
  return out;
}

// Left-out pixels (weight 0) filled by normalised convolution at the smallest scale that reaches them.
cv::Mat filled(const cv::Mat& value, const cv::Mat& weight) {
  cv::Mat out = value.clone();
  cv::Mat unfilled = weight <= 0;
  for (double s = 2; cv::countNonZero(unfilled) > 0 && s <= 256; s *= 2) {
    cv::Mat num, den;
    cv::GaussianBlur(value.mul(weight), num, cv::Size(), s, s, cv::BORDER_REFLECT);
    cv::GaussianBlur(weight, den, cv::Size(), s, s, cv::BORDER_REFLECT);
    cv::Mat ready = (den > 0.05) & unfilled;
    cv::Mat estimate = num / cv::max(den, 1e-9);
    estimate.copyTo(out, ready);
    unfilled &= ~ready;
  }
  out.setTo(0, unfilled);
  return out;
}

// One a trous B3-spline smoothing step with holes of `step` pixels.
cv::Mat b3_smooth(const cv::Mat& in, int step) {
  const int n = 4 * step + 1;
  cv::Mat k = cv::Mat::zeros(1, n, CV_32F);
  const float taps[5] = {1.f / 16, 4.f / 16, 6.f / 16, 4.f / 16, 1.f / 16};
  for (int i = 0; i < 5; ++i) k.at<float>(0, i * step) = taps[i];
  cv::Mat out;
  cv::sepFilter2D(in, out, CV_32F, k, k.t(), cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
  return out;
}

// Standard deviation of each a trous detail scale for unit white noise (Starck & Murtagh).
constexpr double kScaleNoise[] = {0.8908, 0.2007, 0.0856, 0.0413, 0.0205, 0.0103, 0.0052};

// Wavelet shrinkage: detail j shrunk against T = k * noise_j * sigma(p).
cv::Mat shrink(const cv::Mat& y, const cv::Mat& sigma, const ExtractionOptions& o) {
  const int scales = std::clamp(o.scales, 1, 7);
  cv::Mat c = y, out = cv::Mat::zeros(y.size(), CV_32F);
  for (int j = 0; j < scales; ++j) {
    cv::Mat next = b3_smooth(c, 1 << j);
    cv::Mat w = c - next;
    // Non-negative garrote: w (1 - T^2 / w^2) above T, 0 below -- the noise goes as with soft
    // thresholding, but a streak far above its noise keeps its height (soft thresholding takes T off
    // every coefficient, and a thin streak is made of fine-scale ones).
    const cv::Mat t = sigma * static_cast<float>(o.threshold_sigmas * kScaleNoise[j]);
    const cv::Mat t2 = t.mul(t), w2 = cv::max(w.mul(w), 1e-30);
    cv::Mat kept = w.mul(1 - t2 / w2);
    kept.setTo(0, w2 <= t2);
    out += kept;
    c = next;
  }
  return cv::max(out + c, 0.0);
}

}  // namespace

cv::Mat align_flare_to_gt(const cv::Mat& flare, const PairMotion& m) {
  if (m.dx == 0 && m.dy == 0 && m.rotation_deg == 0) return flare.clone();
  const double th = m.rotation_deg * CV_PI / 180, c = std::cos(th), s = std::sin(th);
  const double cx = (flare.cols - 1) / 2.0, cy = (flare.rows - 1) / 2.0;
  // GT pixel p sits at R (p - centre) + centre + t in the flare frame: sample the flare there.
  const cv::Matx23d forward(c, -s, cx + m.dx - (c * cx - s * cy), s, c, cy + m.dy - (s * cx + c * cy));
  cv::Mat out;
  cv::warpAffine(flare, out, cv::Mat(forward), flare.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  return out;
}

ExtractedFlare extract_added_flare(const cv::Mat& gt, const cv::Mat& flare_raw, const PairMotion& motion,
                                   const ExtractionOptions& o) {
  ExtractedFlare r;
  const cv::Mat flare = align_flare_to_gt(flare_raw, motion);
  const cv::Mat gt_y = luminance_of(gt), flare_y = luminance_of(flare);
  r.gt_noise = estimate_sensor_noise(gt, o.clip);
  r.flare_noise = estimate_sensor_noise(flare_raw, o.clip);
  r.sigma.create(gt.size(), CV_32F);
  for (int y = 0; y < gt.rows; ++y) {
    const float *g = gt_y.ptr<float>(y), *f = flare_y.ptr<float>(y);
    float* out = r.sigma.ptr<float>(y);
    for (int x = 0; x < gt.cols; ++x)
      out[x] = static_cast<float>(std::sqrt(std::max(r.gt_noise.variance(g[x]) + r.flare_noise.variance(f[x]), 1e-12)));
  }
  r.gt_clipped = dilated(any_channel_at_least(gt, o.clip), 2);
  r.flare_clipped = any_channel_at_least(flare, o.clip) & ~r.gt_clipped;
  const cv::Mat diff = flare - gt;
  const cv::Mat diff_y = luminance_of(diff);
  r.missing = dilated((diff_y < -o.missing_sigmas * r.sigma) & ~r.gt_clipped, 2);
  cv::Mat out_mask = r.gt_clipped | r.missing | dilated(r.flare_clipped, 1);
  cv::Mat weight(gt.size(), CV_32F, cv::Scalar(1));
  weight.setTo(0, out_mask);
  // Luminance: filled where left out, then shrunk scale by scale against the pixel's own noise.
  const cv::Mat y_clean = shrink(filled(diff_y, weight), r.sigma, o);
  // Chroma: each channel's share of the luminance, from heavily smoothed channels, pulled towards the
  // frame's mean flare colour where the smoothed luminance is within its noise.
  std::vector<cv::Mat> ch;
  cv::split(diff, ch);
  cv::Scalar mean_colour(1, 1, 1);
  {
    cv::Mat strong;
    cv::Mat((diff_y > 5 * r.sigma) & (weight > 0)).convertTo(strong, CV_32F, 1 / 255.0);
    const double ys = cv::sum(diff_y.mul(strong))[0];
    if (ys > 0)
      for (int k = 0; k < 3; ++k) mean_colour[k] = std::max(0.0, cv::sum(ch[k].mul(strong))[0] / ys);
  }
  const double cs = o.chroma_sigma_px;
  std::vector<cv::Mat> smooth(3);
  for (int k = 0; k < 3; ++k) {
    cv::GaussianBlur(filled(ch[k], weight), smooth[k], cv::Size(), cs, cs, cv::BORDER_REFLECT);
  }
  cv::Mat smooth_bgr;
  cv::merge(smooth, smooth_bgr);
  const cv::Mat smooth_y = luminance_of(smooth_bgr);
  const cv::Mat eps =
      r.sigma * static_cast<float>(2.0 / (2 * std::sqrt(CV_PI) * cs));  // 2 sigma of the smoothed luminance
  std::vector<cv::Mat> share(3), out(3);
  for (int k = 0; k < 3; ++k) share[k] = cv::max(smooth[k], 0.0) + eps * mean_colour[k];
  cv::Mat shares;
  cv::merge(share, shares);
  const cv::Mat share_y = cv::max(luminance_of(shares), 1e-12);  // normalised: the shares keep the luminance
  for (int k = 0; k < 3; ++k) out[k] = y_clean.mul(share[k] / share_y);
  cv::merge(out, r.added);
  return r;
}

}  // namespace flarerig::synth
