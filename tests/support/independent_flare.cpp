// The independent generator's scattering flare (oil film + dust on the protective glass), analytic:
//  * a power-law tail (1 + r^2/a^2)^(-beta/2), beta in [2.5, 3.2] (particle scattering, not a Gaussian/disc);
//  * radial streaks, most of them along the wiping direction (oil smears) and its opposite, width growing with r;
//  * a faint corona ring (droplet diffraction);
//  * chromatic: every radius scales with wavelength (R 1.12, G 1, B 0.87), the scattered light is oil-tinted;
//  * energy-conserving: what goes into tail/streaks/ring is taken out of the source's core.
// Plus a weak whole-frame veil (the same lens scattering the dim scene), applied on an 8x-downsampled grid.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "tests/support/independent_detail.h"

namespace flarerig::independent::detail {
namespace {
double uni(std::mt19937_64& g, double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }

constexpr double kGamma = 2.3;  // streak fall-off along its length
double streak_width(double t, double lam) { return lam * (0.7 + 0.02 * t); }
double streak_along(double t, double lam) { return std::pow(1 + t / (5 * lam), -kGamma); }
double streak_norm(double lam) {  // integral over the half-plane of one streak of unit amplitude
  double sum = 0;
  for (double t = 0.25; t < 4000; t += 0.5)
    sum += std::sqrt(2 * CV_PI) * streak_width(t, lam) * streak_along(t, lam) * 0.5;
  return sum;
}
}  // namespace

FlareLens make_lens(uint64_t seed) {
  auto g = stream(seed, 202);
  FlareLens L;
  L.beta = uni(g, 2.5, 3.2);
  L.r0 = uni(g, 2.5, 5.0);
  L.f_tail = uni(g, 0.05, 0.12);
  L.f_streak = uni(g, 0.01, 0.04);
  L.f_ring = uni(g, 0.002, 0.01);
  L.ring_r = uni(g, 18, 40);
  L.ring_w = uni(g, 2, 5);
  const double wipe = uni(g, 0, 2 * CV_PI);
  std::normal_distribution<double> jitter(0, 10 * CV_PI / 180);
  const int n = 3 + int(uni(g, 0, 4));
  double total = 0;
  for (int i = 0; i < n; ++i) {
    double a = i < 2 * n / 3 ? wipe + (i % 2) * CV_PI + jitter(g) : uni(g, 0, 2 * CV_PI);
    L.streak_angles.push_back(a);
    L.streak_gains.push_back(uni(g, 0.3, 1.0));
    total += L.streak_gains.back();
  }
  for (double& w : L.streak_gains) w /= total;
  return L;
}

double add_source_flare(cv::Mat& out, const std::vector<Blob>& blobs, const FlareLens& L, double strength) {
  const double f = std::min(0.6, strength * (L.f_tail + L.f_streak + L.f_ring));
  if (f <= 0) return 0;
  const double k = f / (L.f_tail + L.f_streak + L.f_ring);  // = strength unless clamped
  std::array<double, 3> snorm{}, ringnorm{};
  for (int c = 0; c < 3; ++c) {
    snorm[c] = streak_norm(L.chroma[c]);
    double rr = L.ring_r * L.chroma[c], rw = L.ring_w * L.chroma[c];
    ringnorm[c] = 2 * CV_PI * rr * std::sqrt(2 * CV_PI) * rw;
  }
  for (const Blob& b : blobs) {
    Rgb E{}, A{}, S{}, R{};
    double a2[3], ringr[3], ringw[3];
    for (int c = 0; c < 3; ++c) {
      E[c] = b.rgb[c] * 2 * CV_PI * b.sigma * b.sigma;
      const double a = L.r0 * L.chroma[c];
      a2[c] = a * a;
      A[c] = k * L.f_tail * E[c] * L.tint[c] * (L.beta - 2) / (2 * CV_PI * a * a);
      S[c] = k * L.f_streak * E[c] * L.tint[c] / snorm[c];
      R[c] = k * L.f_ring * E[c] * L.tint[c] / ringnorm[c];
      ringr[c] = L.ring_r * L.chroma[c], ringw[c] = L.ring_w * L.chroma[c];
    }
    const float half_beta = float(L.beta / 2);
    std::vector<double> cs, sn;
    for (double a : L.streak_angles) cs.push_back(std::cos(a)), sn.push_back(std::sin(a));
    for (int y = 0; y < out.rows; ++y) {
      auto* row = out.ptr<cv::Vec3d>(y);
      for (int x = 0; x < out.cols; ++x) {
        const double dx = x - b.cx, dy = y - b.cy, r2 = dx * dx + dy * dy, r = std::sqrt(r2);
        for (int c = 0; c < 3; ++c) {
          double v = A[c] * std::exp(-half_beta * std::log1p(float(r2 / a2[c])));
          double dr = (r - ringr[c]) / ringw[c];
          if (std::abs(dr) < 6) v += R[c] * std::exp(-0.5 * dr * dr);
          row[x][c] += v;
        }
        for (std::size_t i = 0; i < L.streak_angles.size(); ++i) {
          const double t = dx * cs[i] + dy * sn[i];
          if (t <= 0) continue;
          const double d = -dx * sn[i] + dy * cs[i];
          if (std::abs(d) > 6 * streak_width(t, L.chroma[0])) continue;
          for (int c = 0; c < 3; ++c) {
            const double w = streak_width(t, L.chroma[c]);
            row[x][c] += S[c] * L.streak_gains[i] * std::exp(-0.5 * d * d / (w * w)) * streak_along(t, L.chroma[c]);
          }
        }
      }
    }
    add_blobs(out, {b}, -f);  // the scattered light leaves the core (the clean-lens Gaussian)
  }
  return f;
}

void add_veil(cv::Mat& out, const cv::Mat& base, double fraction) {
  if (fraction <= 0) return;
  cv::Mat small, acc, blurred, up;
  cv::resize(base, small, cv::Size(std::max(1, base.cols / 8), std::max(1, base.rows / 8)), 0, 0, cv::INTER_AREA);
  acc = cv::Mat::zeros(small.size(), small.type());
  const double sig[4] = {1.5, 5, 15, 45}, wt[4] = {0.4, 0.3, 0.2, 0.1};  // ~ a power law as a Gaussian sum
  for (int i = 0; i < 4; ++i) {
    cv::GaussianBlur(small, blurred, cv::Size(0, 0), sig[i], sig[i], cv::BORDER_REFLECT);
    acc += blurred * (wt[i] * fraction);
  }
  cv::resize(acc, up, out.size(), 0, 0, cv::INTER_LINEAR);
  out += up;
}

}  // namespace flarerig::independent::detail
