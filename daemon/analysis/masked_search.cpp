// Padfield's masked NCC from six FFT correlations, on masked band-passed levels, coarse to fine.
#include "daemon/analysis/masked_search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

cv::Mat spectrum(const cv::Mat& a, cv::Size padded) {
  cv::Mat p(padded, CV_32F, cv::Scalar(0)), out;
  a.copyTo(p(cv::Rect(0, 0, a.cols, a.rows)));
  cv::dft(p, out, 0, a.rows);
  return out;
}

// corr(a, b)(u) = sum_x a(x) b(x + u), from the spectra, as a padded real image (u modulo the size).
cv::Mat correlate(const cv::Mat& fa, const cv::Mat& fb) {
  cv::Mat prod, out;
  cv::mulSpectrums(fb, fa, prod, 0, true);
  cv::idft(prod, out, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  return out;
}

// Band-pass by normalised convolution (a DoG of the valid pixels only), so the mask edge adds no structure.
cv::Mat masked_band_pass(const cv::Mat& image, const cv::Mat& valid) {
  cv::Mat m;
  valid.convertTo(m, CV_32F, 1.0 / 255);
  const cv::Mat im = image.mul(m);
  auto smooth = [&](double s) {
    cv::Mat a, b;
    cv::GaussianBlur(im, a, cv::Size(), s, s, cv::BORDER_REFLECT);
    cv::GaussianBlur(m, b, cv::Size(), s, s, cv::BORDER_REFLECT);
    return cv::Mat(a / cv::max(b, 1e-3f));
  };
  cv::Mat out = smooth(1.0) - smooth(4.0);
  out.setTo(0, valid == 0);
  return out;
}

struct Level {
  cv::Mat gt, fl, gt_valid, fl_valid;
};

Level half(const Level& l) {
  Level out;
  const cv::Size s(l.gt.cols / 2, l.gt.rows / 2);
  cv::resize(l.gt, out.gt, s, 0, 0, cv::INTER_AREA);
  cv::resize(l.fl, out.fl, s, 0, 0, cv::INTER_AREA);
  auto mask = [&](const cv::Mat& m) {
    cv::Mat f, r;
    m.convertTo(f, CV_32F, 1.0 / 255);
    cv::resize(f, r, s, 0, 0, cv::INTER_AREA);
    return cv::Mat(r > 0.999f);
  };
  out.gt_valid = mask(l.gt_valid);
  out.fl_valid = mask(l.fl_valid);
  return out;
}

double parabola(double l, double c, double r) {
  const double d = l - 2 * c + r;
  if (!(std::abs(d) > 1e-12) || !std::isfinite(d)) return 0;
  return std::clamp(0.5 * (l - r) / d, -0.5, 0.5);
}

MaskedSearchResult search_level(const Level& l, int max_search) {
  MaskedSearchResult r;
  const cv::Mat a = masked_band_pass(l.gt, l.gt_valid), b = masked_band_pass(l.fl, l.fl_valid);
  const cv::Mat s = masked_ncc_surface(a, b, l.gt_valid, l.fl_valid, max_search);
  double best = -2;
  cv::Point at(-1, -1);
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x) {
      const float v = s.at<float>(y, x);
      if (v > best) {
        best = v;
        at = {x, y};
      }
    }
  if (at.x < 0) return r;
  // The surface away from the peak: its median and robust spread (what noise and unrelated structure give).
  constexpr int kExclude = 6;
  std::vector<float> rest;
  double second = -2;
  for (int y = 0; y < s.rows; ++y)
    for (int x = 0; x < s.cols; ++x) {
      const float v = s.at<float>(y, x);
      if (std::isnan(v) || std::hypot(x - at.x, y - at.y) <= kExclude) continue;
      rest.push_back(v);
      second = std::max(second, static_cast<double>(v));
    }
  if (rest.size() < 16) return r;
  const auto mid = rest.begin() + static_cast<long>(rest.size() / 2);
  std::nth_element(rest.begin(), mid, rest.end());
  const double median = *mid;
  for (auto& v : rest) v = std::abs(v - static_cast<float>(median));
  std::nth_element(rest.begin(), mid, rest.end());
  const double spread = std::max(1.4826 * *mid, 1e-6);
  auto value = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= s.cols || y >= s.rows) return best;
    const float v = s.at<float>(y, x);
    return std::isnan(v) ? best : static_cast<double>(v);
  };
  r.peak = best;
  r.significance = (best - median) / spread;
  r.peak_ratio = second > 0 ? best / second : 10.0;
  r.shift = cv::Point2d(at.x - max_search + parabola(value(at.x - 1, at.y), best, value(at.x + 1, at.y)),
                        at.y - max_search + parabola(value(at.x, at.y - 1), best, value(at.x, at.y + 1)));
  return r;
}

}  // namespace

cv::Mat masked_ncc_surface(const cv::Mat& f, const cv::Mat& g, const cv::Mat& f_valid, const cv::Mat& g_valid,
                           int max_search, double min_overlap) {
  cv::Mat mf, mg;
  f_valid.convertTo(mf, CV_32F, 1.0 / 255);
  g_valid.convertTo(mg, CV_32F, 1.0 / 255);
  const cv::Mat F = f.mul(mf), G = g.mul(mg), F2 = F.mul(f), G2 = G.mul(g);
  const cv::Size padded(cv::getOptimalDFTSize(f.cols + max_search + 1), cv::getOptimalDFTSize(f.rows + max_search + 1));
  const cv::Mat sF = spectrum(F, padded), sF2 = spectrum(F2, padded), sMf = spectrum(mf, padded);
  const cv::Mat sG = spectrum(G, padded), sG2 = spectrum(G2, padded), sMg = spectrum(mg, padded);
  const cv::Mat N = correlate(sMf, sMg), Sf = correlate(sF, sMg), Sg = correlate(sMf, sG);
  const cv::Mat Sff = correlate(sF2, sMg), Sgg = correlate(sMf, sG2), Sfg = correlate(sF, sG);
  const int side = 2 * max_search + 1;
  cv::Mat out(side, side, CV_32F, cv::Scalar(kNaN));
  double max_n = 0;
  cv::minMaxLoc(N, nullptr, &max_n);
  for (int dy = -max_search; dy <= max_search; ++dy) {
    const int py = (dy + padded.height) % padded.height;
    for (int dx = -max_search; dx <= max_search; ++dx) {
      const int px = (dx + padded.width) % padded.width;
      const double n = N.at<float>(py, px);
      if (!(n > min_overlap * max_n) || n < 16) continue;
      const double sf = Sf.at<float>(py, px), sg = Sg.at<float>(py, px);
      const double vf = Sff.at<float>(py, px) - sf * sf / n, vg = Sgg.at<float>(py, px) - sg * sg / n;
      if (!(vf > 0) || !(vg > 0)) continue;
      out.at<float>(dy + max_search, dx + max_search) =
          static_cast<float>((Sfg.at<float>(py, px) - sf * sg / n) / std::sqrt(vf * vg));
    }
  }
  return out;
}

MaskedSearchResult masked_global_search(const cv::Mat& gt, const cv::Mat& flare, const cv::Mat& gt_valid,
                                        const cv::Mat& flare_valid, int max_search, double min_significance) {
  std::vector<Level> levels{{gt, flare, gt_valid, flare_valid}};
  while (std::min(levels.back().gt.cols, levels.back().gt.rows) / 2 >= 64 && levels.size() < 4)
    levels.push_back(half(levels.back()));
  // Coarse to fine: the coarsest level has the most photons per pixel (night frames); stop at the first
  // significant peak (the refinement takes it from there), and keep the most significant one if none is.
  MaskedSearchResult best;
  for (int k = static_cast<int>(levels.size()) - 1; k >= 0; --k) {
    const int scale = 1 << k;
    MaskedSearchResult r = search_level(levels[static_cast<size_t>(k)], std::max(4, max_search / scale));
    r.level = k;
    r.shift *= scale;
    r.found = r.significance >= min_significance;
    if (r.found) return r;
    if (r.significance > best.significance) best = r;
  }
  return best;
}

}  // namespace flarerig
