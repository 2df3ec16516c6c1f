// Splat fast path: separable full-resolution core + compensated low-resolution tail (splat_lowrank.h).
#include "daemon/optics/splat_lowrank.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

namespace flarerig::optics {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kPassband = 0.8;  // K passes |w| < 0.8 pi/f untouched, then a raised cosine to 0 at pi/f
constexpr double kMaxGain = 2.0;   // the compensation of D then U is capped (it would amplify aliasing)

// Response at frequency w (rad/px) of the mean over f pixels, centred.
double block_mean_response(double w, int f) {
  const double s = std::sin(w / 2);
  return std::abs(s) < 1e-12 ? 1.0 : std::sin(f * w / 2) / (f * s);
}

// Response of bilinear upsampling by f from block centres (cv::resize INTER_LINEAR): the triangle of
// half-width f sampled at the full-resolution offsets from a block centre, k - (f - 1)/2.
double bilinear_up_response(double w, int f) {
  const double d = 0.5 * (f - 1) - std::floor(0.5 * (f - 1));
  double s = 0;
  for (int i = -f - 1; i <= f + 1; ++i) {
    const double x = i + d, t = std::max(0.0, 1.0 - std::abs(x) / f);
    s += t * std::cos(w * x);
  }
  return s / f;
}

double raised_cosine_edge(double w, int f) {
  const double a = std::abs(w) / (kPi / f);
  if (a >= 1) return 0;
  if (a <= kPassband) return 1;
  return 0.5 + 0.5 * std::cos(kPi * (a - kPassband) / (1 - kPassband));
}

// The low-resolution kernel of a centred full-resolution kernel `k` (odd, square): band-limited, the
// D-then-U response divided out, sampled every f pixels about the centre and scaled by f^2. The kernel
// is placed with its centre at (0, 0) of a circular DFT grid, so filtering it introduces no shift.
cv::Mat design_small_kernel(const cv::Mat& k, int f) {
  const int c = k.rows / 2, n = cv::getOptimalDFTSize(k.rows);
  cv::Mat grid(n, n, CV_32F, cv::Scalar(0));
  for (int y = 0; y < k.rows; ++y)
    for (int x = 0; x < k.cols; ++x) grid.at<float>((y - c + n) % n, (x - c + n) % n) = k.at<float>(y, x);
  std::vector<double> gain(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const int q = i <= n / 2 ? i : i - n;
    const double w = 2 * kPi * q / n, lp = raised_cosine_edge(w, f);
    const double g = block_mean_response(w, f) * bilinear_up_response(w, f);
    gain[static_cast<size_t>(i)] = lp == 0 ? 0 : lp * std::min(kMaxGain, 1.0 / std::max(g, 1e-6));
  }
  cv::Mat spectrum;
  cv::dft(grid, spectrum, cv::DFT_COMPLEX_OUTPUT);
  for (int y = 0; y < n; ++y) {
    auto* row = spectrum.ptr<cv::Vec2f>(y);
    for (int x = 0; x < n; ++x)
      row[x] *= static_cast<float>(gain[static_cast<size_t>(y)] * gain[static_cast<size_t>(x)]);
  }
  cv::dft(spectrum, grid, cv::DFT_INVERSE | cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  const int half = c / f;
  cv::Mat small(2 * half + 1, 2 * half + 1, CV_32F);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x)
      small.at<float>(y, x) =
          static_cast<float>(f * f) * grid.at<float>(((y - half) * f + n) % n, ((x - half) * f + n) % n);
  return small;
}

// Centred odd-sized copy of a PSF (the sim's PSFs are even-sized with the centre at size/2).
cv::Mat odd_centred(const cv::Mat& psf) {
  cv::Mat out(psf.rows | 1, psf.cols | 1, CV_32F, cv::Scalar(0));
  psf.copyTo(out(cv::Rect(0, 0, psf.cols, psf.rows)));
  return out;
}

// conv(a, ka) + conv(b, kb) ("same" size, zero padded, kernels centred and of one size), one inverse DFT.
cv::Mat fft_convolve_pair(const cv::Mat& a, const cv::Mat& ka, const cv::Mat& b, const cv::Mat& kb) {
  const cv::Size full(a.cols + ka.cols - 1, a.rows + ka.rows - 1);
  const cv::Size dft(cv::getOptimalDFTSize(full.width), cv::getOptimalDFTSize(full.height));
  auto spectrum = [&](const cv::Mat& m) {
    cv::Mat s(dft, CV_32F, cv::Scalar(0));
    m.copyTo(s(cv::Rect(0, 0, m.cols, m.rows)));
    cv::dft(s, s, 0, m.rows);
    return s;
  };
  cv::Mat sum = spectrum(a), part;
  cv::mulSpectrums(sum, spectrum(ka), sum, 0);
  if (!b.empty()) {
    cv::mulSpectrums(spectrum(b), spectrum(kb), part, 0);
    sum += part;
  }
  cv::dft(sum, sum, cv::DFT_INVERSE | cv::DFT_SCALE, full.height);
  return sum(cv::Rect(ka.cols / 2, ka.rows / 2, a.cols, a.rows));
}

}  // namespace

cv::Size lowrank_small_size(cv::Size frame, int f) { return {(frame.width + f - 1) / f, (frame.height + f - 1) / f}; }

LowRankPsf prepare_lowrank(const std::array<cv::Mat, 3>& background, const std::array<cv::Mat, 3>& sources,
                           const LowRankOptions& o) {
  LowRankPsf out;
  out.factor = std::max(1, o.factor);
  std::array<cv::Mat, 3> psf, src;
  for (int b = 0; b < 3; ++b) {
    psf[b] = odd_centred(background[b]);
    src[b] = odd_centred(sources[b]);
  }
  const int n = psf[1].rows, c = n / 2, rc = std::clamp(o.core_radius, 0, c);
  const cv::Rect core_rect(c - rc, c - rc, 2 * rc + 1, 2 * rc + 1);
  cv::Mat w, u, vt, core_sum(core_rect.size(), CV_32F, cv::Scalar(0));
  cv::SVD::compute(psf[1](core_rect), w, u, vt);
  for (int i = 0; i < std::clamp(o.core_rank, 0, core_rect.height); ++i) {
    const float s = std::sqrt(w.at<float>(i));
    cv::Mat ky = u.col(i) * s, kx = vt.row(i).t() * s;
    core_sum += ky * kx.t();
    cv::flip(ky, ky, 0);
    cv::flip(kx, kx, 0);
    out.core_y.push_back(ky);
    out.core_x.push_back(kx);
  }
  // The sources' window: 1 within 0.75 R, a raised cosine to 0 at R.
  const double r_out = std::max(1, o.source_radius), r_in = 0.75 * r_out;
  cv::Mat window(n, n, CV_32F);
  bool cut = false;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double r = std::hypot(x - c, y - c), a = std::clamp((r_out - r) / (r_out - r_in), 0.0, 1.0);
      window.at<float>(y, x) = static_cast<float>(0.5 - 0.5 * std::cos(kPi * a));
      cut = cut || a < 1;
    }
  const int hn = std::min(c, static_cast<int>(std::ceil(r_out)));
  cv::parallel_for_(cv::Range(0, 3), [&](const cv::Range& r) {
    for (int b = r.start; b < r.end; ++b) {
      out.whole[b] = src[b];
      cv::Mat tail = psf[b].clone();
      tail(core_rect) -= core_sum;  // what the core leaves out goes into the tail
      if (out.factor == 1) {        // no shortcut: the tail at full resolution, sources get the whole PSF
        out.tail[b] = tail;
        out.near[b] = src[b];
        continue;
      }
      out.tail[b] = design_small_kernel(tail, out.factor);
      const cv::Mat near = src[b].mul(window);
      out.near[b] = near(cv::Rect(c - hn, c - hn, 2 * hn + 1, 2 * hn + 1)).clone();
      if (cut) out.far[b] = design_small_kernel(src[b] - near, out.factor);
    }
  });
  return out;
}

cv::Mat lowrank_convolve(const cv::Mat& bg, const std::vector<SmallSource>& sources, const LowRankPsf& p) {
  cv::Mat out, part;
  for (size_t i = 0; i < p.core_x.size(); ++i) {
    cv::sepFilter2D(bg, i == 0 ? out : part, CV_32F, p.core_x[i], p.core_y[i], cv::Point(-1, -1), 0,
                    cv::BORDER_CONSTANT);
    if (i > 0) out += part;
  }
  if (out.empty()) out = cv::Mat(bg.size(), bg.type(), cv::Scalar::all(0));
  const int f = p.factor;
  std::vector<cv::Mat> bands;
  if (f == 1) {
    cv::split(bg, bands);
    cv::Mat none;
    for (int b = 0; b < 3; ++b) bands[b] = fft_convolve_pair(bands[b], p.tail[b], none, none);
    cv::merge(bands, part);
    return out + part;
  }
  // D: block means of the frame padded with zeros to a multiple of f.
  const cv::Size small_size = lowrank_small_size(bg.size(), f), padded(small_size.width * f, small_size.height * f);
  cv::Mat bg_small, lit_small, lit;
  if (padded == bg.size()) {
    cv::resize(bg, bg_small, small_size, 0, 0, cv::INTER_AREA);
  } else {
    cv::Mat bg_padded;
    cv::copyMakeBorder(bg, bg_padded, 0, padded.height - bg.rows, 0, padded.width - bg.cols, cv::BORDER_CONSTANT, 0);
    cv::resize(bg_padded, bg_small, small_size, 0, 0, cv::INTER_AREA);
  }
  cv::split(bg_small, bands);
  cv::Mat none;
  cv::parallel_for_(cv::Range(0, 3), [&](const cv::Range& r) {
    for (int b = r.start; b < r.end; ++b) bands[b] = fft_convolve_pair(bands[b], p.tail[b], none, none);
  });
  // The sources' far tails, each by a small FFT at 1/f (a source is a few blocks; one spectrum per source).
  if (!sources.empty() && !p.far[0].empty()) {
    int largest = 0;
    for (const auto& s : sources) largest = std::max({largest, s.patch.rows, s.patch.cols});
    const int k = p.far[0].rows, side = cv::getOptimalDFTSize(largest + k - 1);
    std::array<cv::Mat, 3> far;
    for (int b = 0; b < 3; ++b) {
      far[b] = cv::Mat(side, side, CV_32F, cv::Scalar(0));
      p.far[b].copyTo(far[b](cv::Rect(0, 0, k, k)));
      cv::dft(far[b], far[b], 0, k);
    }
    for (const auto& s : sources) {
      cv::Mat spectrum(side, side, CV_32F, cv::Scalar(0)), lit_source;
      s.patch.copyTo(spectrum(cv::Rect(0, 0, s.patch.cols, s.patch.rows)));
      cv::dft(spectrum, spectrum, 0, s.patch.rows);
      const cv::Rect full(s.origin - cv::Point(k / 2, k / 2), cv::Size(s.patch.cols + k - 1, s.patch.rows + k - 1));
      const cv::Rect clipped = full & cv::Rect(0, 0, small_size.width, small_size.height);
      if (clipped.area() == 0) continue;
      for (int b = 0; b < 3; ++b) {
        cv::mulSpectrums(spectrum, far[b], lit_source, 0);
        cv::dft(lit_source, lit_source, cv::DFT_INVERSE | cv::DFT_SCALE, full.height);
        cv::Mat roi = bands[b](clipped);
        cv::scaleAdd(lit_source(clipped - full.tl()), s.flux[b], roi, roi);
      }
    }
  }
  cv::merge(bands, lit_small);
  // U: bilinear, block centre to block centre.
  cv::resize(lit_small, lit, padded, 0, 0, cv::INTER_LINEAR);
  out += lit(cv::Rect(0, 0, bg.cols, bg.rows));
  return out;
}

}  // namespace flarerig::optics
