// Poissonian-Gaussian noise fit (var = a + b I) from a frame's second differences, binned by intensity.
#include "daemon/analysis/noise_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

constexpr int kBins = 28;
constexpr double kLowest = 1e-4;  // bin 0 holds everything darker
constexpr int kMinPerBin = 300;

int bin_of(double m, double clip) {
  if (m <= kLowest) return 0;
  const double t = std::log(m / kLowest) / std::log(clip / kLowest);
  return std::clamp(1 + static_cast<int>(t * (kBins - 1)), 1, kBins - 1);
}

double mad(std::vector<float>& v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<long>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  const float med = *mid;
  for (auto& x : v) x = std::abs(x - med);
  std::nth_element(v.begin(), mid, v.end());
  return 1.4826 * *mid;
}

}  // namespace

SensorNoise estimate_sensor_noise(const cv::Mat& input, double clip, int max_samples) {
  SensorNoise out;
  cv::Mat lum = input.channels() == 1 ? input : to_luminance(input);
  if (lum.depth() != CV_32F) lum.convertTo(lum, CV_32F);
  if (lum.rows < 3 || lum.cols < 3) return out;
  // Rows spread over the frame, each with its neighbours above and below.
  const int step =
      std::max(1, static_cast<int>(static_cast<long long>(lum.rows) * lum.cols / std::max(1, max_samples)));
  std::array<std::vector<float>, kBins> eh, ev;
  std::array<double, kBins> sum{};
  const float c = static_cast<float>(clip);
  for (int y = 1; y + 1 < lum.rows; y += step) {
    const float* up = lum.ptr<float>(y - 1);
    const float* row = lum.ptr<float>(y);
    const float* dn = lum.ptr<float>(y + 1);
    for (int x = 1; x + 1 < lum.cols; ++x) {
      const float l = row[x - 1], r = row[x + 1], u = up[x], d = dn[x], p = row[x];
      if (std::max({l, r, u, d, p}) >= c) continue;
      const double m = (l + r + u + d + p) / 5.0;
      const int b = bin_of(m, clip);
      eh[static_cast<size_t>(b)].push_back(p - 0.5f * (l + r));
      ev[static_cast<size_t>(b)].push_back(p - 0.5f * (u + d));
      sum[static_cast<size_t>(b)] += m;
    }
  }
  // Per bin: the variance of I from the cleaner of the two directions (an edge spoils only one of them).
  struct Point {
    double mean, var, n;
  };
  std::vector<Point> pts;
  double all_var = 0, all_n = 0;
  for (int b = 0; b < kBins; ++b) {
    const size_t n = eh[static_cast<size_t>(b)].size();
    if (n < kMinPerBin) continue;
    const double s = std::min(mad(eh[static_cast<size_t>(b)]), mad(ev[static_cast<size_t>(b)]));
    const double var = s * s / 1.5;  // p - (l + r) / 2 has 1.5 var(I) on a flat area
    pts.push_back({sum[static_cast<size_t>(b)] / static_cast<double>(n), var, static_cast<double>(n)});
    all_var += var * static_cast<double>(n);
    all_n += static_cast<double>(n);
  }
  if (all_n > 0) out.read_variance = all_var / all_n;
  if (pts.size() < 2) return out;
  // Weighted least squares for var = a + b m; a bin's variance estimate has a relative error ~ 1/sqrt(n),
  // so its weight is n / var^2 (the model's var after the first pass).
  double a = out.read_variance, slope = 0;
  for (int pass = 0; pass < 3; ++pass) {
    double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& p : pts) {
      const double model = pass == 0 ? p.var : std::max(1e-14, a + slope * p.mean);
      const double w = p.n / (model * model);
      sw += w;
      sx += w * p.mean;
      sy += w * p.var;
      sxx += w * p.mean * p.mean;
      sxy += w * p.mean * p.var;
    }
    const double det = sw * sxx - sx * sx;
    if (!(det > 0)) break;
    slope = (sw * sxy - sx * sy) / det;
    a = (sy - slope * sx) / sw;
    if (slope < 0) {
      slope = 0;
      a = sy / sw;
    }
    if (a < 0) {  // through the origin: pure shot noise
      a = 0;
      slope = sxx > 0 ? sxy / sxx : 0;
    }
  }
  out.read_variance = std::max(a, 1e-14);
  out.gain = std::max(slope, 0.0);
  out.measured = true;
  // The table: each bin's variance, smoothed with its neighbours (a bin's MAD is good to ~7 %), never
  // below the quantisation floor.
  for (size_t i = 0; i < pts.size(); ++i) {
    double v = 0, wsum = 0;
    for (size_t j = i > 0 ? i - 1 : 0; j <= std::min(pts.size() - 1, i + 1); ++j) {
      const double w = j == i ? 2.0 : 1.0;
      v += w * pts[j].var;
      wsum += w;
    }
    out.table_signal.push_back(pts[i].mean);
    out.table_variance.push_back(std::max(v / wsum, 1e-14));
  }
  out.bins_used = static_cast<int>(pts.size());
  return out;
}

}  // namespace flarerig
