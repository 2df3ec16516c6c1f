// The independent generator's sensor (Poisson electrons, full well, read + row noise, PRNU, black level, ADC)
// and the oracle Cramér–Rao bound of the static check's translation.
#include <algorithm>
#include <cmath>

#include "tests/support/independent_detail.h"
#include "tests/support/independent_frames.h"

namespace flarerig::independent {
namespace {
double white_dn(const SensorModel& s) { return std::ldexp(1.0, s.bits) - 1; }
constexpr double kLuma[3] = {0.2126, 0.7152, 0.0722};  // Rec.709 linear, RGB order

// An exact Poisson sample: libstdc++'s std::poisson_distribution for small means (product of uniforms), and
// for lambda >= 10 Hörmann's PTRS transformed rejection with squeeze (Insurance Math. Econ. 1993; NumPy uses
// it) -- exact too, but without std's per-mean set-up of lgamma tables, which a new mean every pixel pays.
double poisson(std::mt19937_64& g, double lam) {
  if (lam < 10) return double(std::poisson_distribution<long long>(lam)(g));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double slam = std::sqrt(lam), loglam = std::log(lam), b = 0.931 + 2.53 * slam, a = -0.059 + 0.02483 * b;
  const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4), vr = 0.9277 - 3.6224 / (b - 2);
  for (;;) {
    const double u = uni(g) - 0.5, v = uni(g), us = 0.5 - std::abs(u);
    const double k = std::floor((2 * a / us + b) * u + lam + 0.43);
    if (us >= 0.07 && v <= vr) return k;
    if (k < 0 || (us < 0.013 && v > us)) continue;
    if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <= -lam + k * loglam - std::lgamma(k + 1))
      return k;
  }
}
}  // namespace

cv::Mat expose(const cv::Mat& radiance, const SensorModel& s, uint64_t noise_seed, uint64_t prnu_seed) {
  CV_Assert(radiance.channels() == 3 && (radiance.depth() == CV_32F || radiance.depth() == CV_64F));
  cv::Mat rad;
  radiance.convertTo(rad, CV_64F);
  const double fw = s.full_well_e, wdn = white_dn(s), span = wdn - s.black_level_dn, dn_per_e = span / fw;
  auto noise = detail::stream(noise_seed, 303);
  const uint64_t fixed = detail::splitmix64(prnu_seed ^ 0x404);
  std::normal_distribution<double> gauss(0.0, 1.0);
  cv::Mat out(rad.size(), CV_32FC3);
  for (int y = 0; y < rad.rows; ++y) {
    double row_off[3];
    for (double& r : row_off) r = s.row_noise_e * gauss(noise);
    const auto* in = rad.ptr<cv::Vec3d>(y);
    auto* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < rad.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        // PRNU: a fixed pattern hashed from (pixel, channel, prnu_seed), uniform with RMS s.prnu
        const uint64_t h = detail::splitmix64(fixed + uint64_t((y * rad.cols + x) * 3 + c));
        const double gain = 1 + s.prnu * std::sqrt(3.0) * (double(h >> 11) * 0x1.0p-52 - 1.0);
        const double lambda = std::max(0.0, in[x][c]) * fw * gain;
        double electrons = 0;
        if (lambda >= 4 * fw)
          electrons = fw;  // far beyond the well: no need to sample
        else if (lambda > 0)
          electrons = poisson(noise, lambda);
        if (electrons >= fw) {
          o[x][c] = 1.0f;  // the well is full: the ADC reads white
          continue;
        }
        const double v = electrons + s.read_noise_e * gauss(noise) + row_off[c];
        const double dn = std::clamp(std::round(s.black_level_dn + v * dn_per_e), 0.0, wdn);
        o[x][c] = float((dn - s.black_level_dn) / span);
      }
  }
  return out;
}

cv::Mat noise_variance(const cv::Mat& clean, const SensorModel& s) {
  cv::Mat c64, out;
  clean.convertTo(c64, CV_64F);
  const double fw = s.full_well_e, q = 1.0 / (white_dn(s) - s.black_level_dn);
  const double read2 = (s.read_noise_e / fw) * (s.read_noise_e / fw) + q * q / 12;
  out.create(clean.size(), CV_64FC(clean.channels()));
  const int n = clean.rows * clean.cols * clean.channels();
  const double* in = c64.ptr<double>();
  double* o = out.ptr<double>();
  for (int i = 0; i < n; ++i) o[i] = read2 + std::clamp(in[i], 0.0, 1.0) / fw;
  return out;
}

Crb oracle_crb(const NightPair& p) {
  const cv::Mat vg = noise_variance(p.gt_clean, p.sensor), vf = noise_variance(p.flare_clean, p.sensor);
  double fx = 0, fy = 0;
  for (int y = 0; y < p.gt_clean.rows; ++y)
    for (int x = 0; x < p.gt_clean.cols; ++x) {
      if (p.source_mask.at<uchar>(y, x) || p.moving_object.contains({x, y})) continue;
      const auto& g = p.gt_clean.at<cv::Vec3f>(y, x);
      const auto& f = p.flare_clean.at<cv::Vec3f>(y, x);
      if (std::max({g[0], g[1], g[2], f[0], f[1], f[2]}) >= 1.0f) continue;
      const auto& dx = p.gt_dx.at<cv::Vec3f>(y, x);
      const auto& dy = p.gt_dy.at<cv::Vec3f>(y, x);
      const auto& a = vg.at<cv::Vec3d>(y, x);
      const auto& b = vf.at<cv::Vec3d>(y, x);
      double gx = 0, gy = 0, var = 0;
      for (int c = 0; c < 3; ++c) {
        gx += kLuma[c] * dx[c], gy += kLuma[c] * dy[c];
        var += kLuma[c] * kLuma[c] * (a[c] + b[c]);
      }
      fx += gx * gx / var, fy += gy * gy / var;
    }
  return {fx > 0 ? 1 / std::sqrt(fx) : INFINITY, fy > 0 ? 1 / std::sqrt(fy) : INFINITY};
}

double oracle_crb_px(const NightPair& p) {
  const Crb c = oracle_crb(p);
  return std::max(c.x, c.y);
}

}  // namespace flarerig::independent
