// Gradient correlation with DFT upsampling by matrix products (no full upsampled FFT is needed).
#include "daemon/analysis/subpixel_shift.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

using cd = std::complex<double>;

// Signed frequency of DFT index i for length n.
inline double signed_freq(int i, int n) { return i < (n + 1) / 2 ? i : i - n; }

// Correlation (real part) on a (rows x cols) grid of sub-pixel offsets around (y0, x0) with step 1/up.
cv::Mat upsampled_correlation(const cv::Mat& cps, double y0, double x0, int up, int rows, int cols) {
  const int m = cps.rows, n = cps.cols;
  const int hr = rows / 2, hc = cols / 2;
  cv::Mat kr(rows, m, CV_64FC2), kc(n, cols, CV_64FC2);
  for (int k = 0; k < rows; ++k) {
    const double y = y0 + static_cast<double>(k - hr) / up;
    auto* row = kr.ptr<cv::Vec2d>(k);
    for (int u = 0; u < m; ++u) {
      const double a = 2 * std::numbers::pi * signed_freq(u, m) * y / m;
      row[u] = {std::cos(a), std::sin(a)};
    }
  }
  for (int v = 0; v < n; ++v) {
    auto* row = kc.ptr<cv::Vec2d>(v);
    const double f = signed_freq(v, n);
    for (int l = 0; l < cols; ++l) {
      const double x = x0 + static_cast<double>(l - hc) / up;
      const double a = 2 * std::numbers::pi * f * x / n;
      row[l] = {std::cos(a), std::sin(a)};
    }
  }
  cv::Mat tmp, out;
  cv::gemm(kr, cps, 1.0, cv::noArray(), 0.0, tmp);
  cv::gemm(tmp, kc, 1.0, cv::noArray(), 0.0, out);
  std::vector<cv::Mat> parts;
  cv::split(out, parts);
  return parts[0];
}

// Vertex of the parabola through three samples (offset in [-0.5, 0.5]).
double parabolic_offset(double left, double centre, double right) {
  const double denom = left - 2 * centre + right;
  if (!(std::abs(denom) > 1e-300)) return 0;
  return std::clamp(0.5 * (left - right) / denom, -0.5, 0.5);
}

cv::Mat windowed_spectrum(const cv::Mat& structure, const cv::Mat& window) {
  std::vector<cv::Mat> ch;
  cv::split(structure, ch);
  for (auto& c : ch) c = c.mul(window);
  cv::Mat complex_img, spectrum;
  cv::merge(ch, complex_img);
  cv::dft(complex_img, spectrum, cv::DFT_COMPLEX_OUTPUT);
  return spectrum;
}

double energy(const cv::Mat& spectrum) {
  cv::Mat mag;
  std::vector<cv::Mat> ch;
  cv::split(spectrum, ch);
  cv::magnitude(ch[0], ch[1], mag);
  return cv::norm(mag, cv::NORM_L2SQR);
}

}  // namespace

double gradient_noise(const cv::Mat& luminance, double smooth_sigma) {
  cv::Mat s, gx;
  if (smooth_sigma > 0)
    cv::GaussianBlur(luminance, s, cv::Size(), smooth_sigma, smooth_sigma, cv::BORDER_REFLECT);
  else
    s = luminance;
  cv::Sobel(s, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  std::vector<float> v;
  const int step = std::max<int>(1, static_cast<int>(gx.total() / 250000));
  const float* p = gx.ptr<float>();
  for (size_t i = 0; i < gx.total(); i += step) v.push_back(std::abs(p[i]));
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return 1.4826 * v[v.size() / 2];
}

cv::Mat structure_image(const cv::Mat& luminance, const cv::Mat& ignore, double smooth_sigma, double noise_floor,
                        double highpass_sigma) {
  cv::Mat s, gx, gy;
  if (smooth_sigma > 0)
    cv::GaussianBlur(luminance, s, cv::Size(), smooth_sigma, smooth_sigma, cv::BORDER_REFLECT);
  else
    s = luminance;
  if (highpass_sigma > 0) {
    // Band-pass: glare halos and haze are smooth; their gradients would pull the estimate.
    cv::Mat low;
    cv::GaussianBlur(luminance, low, cv::Size(), highpass_sigma, highpass_sigma, cv::BORDER_REFLECT);
    s = s - low;
  }
  cv::Sobel(s, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(s, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::Mat local = gx.mul(gx) + gy.mul(gy);
  if (!ignore.empty()) local.setTo(0, ignore);
  cv::GaussianBlur(local, local, cv::Size(), 8.0, 8.0, cv::BORDER_REFLECT);
  const double floor2 = 9.0 * noise_floor * noise_floor + 1e-20;
  cv::Mat norm;
  cv::sqrt(local + floor2, norm);
  cv::divide(gx, norm, gx);
  cv::divide(gy, norm, gy);
  if (!ignore.empty()) {
    // Feather the ignored region so that its edge does not become structure of its own.
    cv::Mat keep;
    cv::Mat inv = ignore == 0;
    inv.convertTo(keep, CV_32F, 1.0 / 255.0);
    cv::GaussianBlur(keep, keep, cv::Size(), 2.0, 2.0, cv::BORDER_REFLECT);
    gx = gx.mul(keep);
    gy = gy.mul(keep);
  }
  cv::Mat out;
  cv::merge(std::vector<cv::Mat>{gx, gy}, out);
  return out;
}

ShiftEstimate estimate_shift(const cv::Mat& a, const cv::Mat& b, int upsample, int max_search_px) {
  ShiftEstimate est;
  CV_Assert(a.size() == b.size() && a.type() == CV_32FC2 && b.type() == CV_32FC2);
  cv::Mat window;
  cv::createHanningWindow(window, a.size(), CV_32F);
  cv::Mat fa = windowed_spectrum(a, window), fb = windowed_spectrum(b, window);
  const double ea = energy(fa), eb = energy(fb);
  if (!(ea > 0 && eb > 0)) return est;
  cv::Mat cps;
  cv::mulSpectrums(fb, fa, cps, 0, true);  // Fb * conj(Fa): the peak sits at +d when b(x) = a(x - d)
  cv::Mat corr_c;
  cv::idft(cps, corr_c, cv::DFT_COMPLEX_OUTPUT);
  std::vector<cv::Mat> parts;
  cv::split(corr_c, parts);
  const cv::Mat& corr = parts[0];
  const int m = corr.rows, n = corr.cols;
  const int sy = std::min(max_search_px, m / 2 - 1), sx = std::min(max_search_px, n / 2 - 1);
  auto at = [&](int dy, int dx) { return static_cast<double>(corr.at<float>((dy + m) % m, (dx + n) % n)); };
  double best = -1e300;
  int by = 0, bx = 0;
  for (int dy = -sy; dy <= sy; ++dy)
    for (int dx = -sx; dx <= sx; ++dx)
      if (double v = at(dy, dx); v > best) {
        best = v;
        by = dy;
        bx = dx;
      }
  double second = 0;
  for (int dy = -sy; dy <= sy; ++dy)
    for (int dx = -sx; dx <= sx; ++dx) {
      if (std::abs(dy - by) <= 2 && std::abs(dx - bx) <= 2) continue;
      // local maxima only, so the peak's own shoulder does not count
      double v = at(dy, dx);
      if (v > second && v >= at(dy - 1, dx) && v >= at(dy + 1, dx) && v >= at(dy, dx - 1) && v >= at(dy, dx + 1))
        second = v;
    }
  // Unscaled IDFT = M N sum_x b conj(a); spectral energies = M N sum |x|^2: the M N factors cancel.
  const double scale = 1.0 / std::sqrt(ea * eb);
  est.peak = best * scale;
  est.peak_ratio = second > 0 ? best / second : 1e3;
  est.dx = bx;
  est.dy = by;
  if (upsample > 1) {
    // Coarse to fine: the peak on a 1/10 px grid over +-0.75 px around the integer peak, then the
    // 1/upsample grid over +-1.5 coarse steps around that, then a parabola. The correlation peak is
    // smooth (the structure images are smoothed), so this finds the same grid maximum as one
    // 1.5 x upsample square grid at a fraction of its cost (the matrix products grow with the grid side).
    cv::Mat cps64;
    cps.convertTo(cps64, CV_64FC2);
    double cy = by, cx = bx;
    int step = 1;
    if (upsample > 20) {
      step = 10;
      const int size = 15;  // +-0.7 px at 0.1 px
      cv::Mat up = upsampled_correlation(cps64, cy, cx, step, size, size);
      cv::Point p;
      cv::minMaxLoc(up, nullptr, nullptr, nullptr, &p);
      cy += static_cast<double>(p.y - size / 2) / step;
      cx += static_cast<double>(p.x - size / 2) / step;
    }
    // Fine grid: +-0.75 px when there was no coarse step, else +-1.5 coarse steps.
    const int size = step == 1 ? static_cast<int>(std::ceil(1.5 * upsample)) | 1
                               : static_cast<int>(std::ceil(3.0 * upsample / step)) | 1;
    cv::Mat up = upsampled_correlation(cps64, cy, cx, upsample, size, size);
    cv::Point p;
    cv::minMaxLoc(up, nullptr, nullptr, nullptr, &p);
    double fy = 0, fx = 0;
    if (p.y > 0 && p.y < up.rows - 1)
      fy = parabolic_offset(up.at<double>(p.y - 1, p.x), up.at<double>(p.y, p.x), up.at<double>(p.y + 1, p.x));
    if (p.x > 0 && p.x < up.cols - 1)
      fx = parabolic_offset(up.at<double>(p.y, p.x - 1), up.at<double>(p.y, p.x), up.at<double>(p.y, p.x + 1));
    est.dy = cy + (p.y - size / 2 + fy) / upsample;
    est.dx = cx + (p.x - size / 2 + fx) / upsample;
  } else {
    est.dy = by + parabolic_offset(at(by - 1, bx), best, at(by + 1, bx));
    est.dx = bx + parabolic_offset(at(by, bx - 1), best, at(by, bx + 1));
  }
  est.valid = std::isfinite(est.dx) && std::isfinite(est.dy);
  return est;
}

}  // namespace flarerig
