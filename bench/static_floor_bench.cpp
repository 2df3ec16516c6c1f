// The lens-change floor: clean GT -> oil pairs have a camera-motion truth, but the oil PSF is asymmetric, so
// "where the image is" depends on the frequencies one looks at. Per pair: the check's error with everything
// on, its error on the same scene with no motion, noise, sources or ghosts (the pure lens effect), and the
// flare lens's PSF displacement against the GT lens's: its centroid (first moment) and its phase slope
// in frequency bands (the sim registers every contaminated PSF by the phase slope over |k| <= 1/4).
#include "bench/static_floor_bench.h"
#include "bench/pair_cache.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "daemon/analysis/static_check.h"
#include "daemon/optics/lens_state.h"
#include "daemon/optics/pupil_psf.h"
#include "mocks/sim/sim_pair.h"

namespace flarerig::bench {
namespace {

// Luminance PSF (Rec. 709 weights over the B, G, R bands), CV_64F, unit sum.
cv::Mat luminance_psf(const optics::PsfSet& set) {
  cv::Mat out = cv::Mat::zeros(set.band[0].size(), CV_64F);
  const std::array<double, 3> w = {0.0722, 0.7152, 0.2126};
  for (size_t b = 0; b < 3; ++b) {
    cv::Mat f;
    set.band[b].convertTo(f, CV_64F);
    out += w[b] * f;
  }
  return out / cv::sum(out)[0];
}

cv::Point2d centroid(const cv::Mat& psf) {
  double sx = 0, sy = 0, s = 0;
  for (int y = 0; y < psf.rows; ++y)
    for (int x = 0; x < psf.cols; ++x) {
      const double v = psf.at<double>(y, x);
      sx += v * x;
      sy += v * y;
      s += v;
    }
  return {sx / s, sy / s};
}

// Shift of `psf` against `ref` (psf(x) = ref(x - s)) from the cross-power phase slope over the ring
// lo <= |k| < hi (cycles/px), weighted by |k|^2 |cross power| as a gradient registration weighs it.
cv::Point2d phase_slope(const cv::Mat& psf, const cv::Mat& ref, double lo, double hi) {
  cv::Mat a, b, cross;
  cv::dft(psf, a, cv::DFT_COMPLEX_OUTPUT);
  cv::dft(ref, b, cv::DFT_COMPLEX_OUTPUT);
  cv::mulSpectrums(a, b, cross, 0, true);
  const int n = psf.rows;
  double sxx = 0, sxy = 0, syy = 0, bx = 0, by = 0;
  for (int v = 0; v < n; ++v)
    for (int u = 0; u < n; ++u) {
      const double ku = (u < n / 2 ? u : u - n) / static_cast<double>(n),
                   kv = (v < n / 2 ? v : v - n) / static_cast<double>(n);
      const double k = std::hypot(ku, kv);
      if (k == 0 || k < lo || k >= hi) continue;
      const cv::Vec2d c = cross.at<cv::Vec2d>(v, u);
      const double w = std::hypot(c[0], c[1]) * k * k;
      const double phase = std::atan2(c[1], c[0]);  // = -2 pi (ku sx + kv sy)
      sxx += w * ku * ku;
      sxy += w * ku * kv;
      syy += w * kv * kv;
      bx += w * ku * phase;
      by += w * kv * phase;
    }
  const double det = sxx * syy - sxy * sxy;
  if (!(std::abs(det) > 0)) return {0, 0};
  return {-(syy * bx - sxy * by) / det / (2 * std::numbers::pi), -(sxx * by - sxy * bx) / det / (2 * std::numbers::pi)};
}

std::string vec(cv::Point2d p) { return fmt::format("{:+.4f}, {:+.4f}", p.x, p.y); }

}  // namespace

void static_floor_bench() {
  const StaticCheckOptions o;
  std::printf(
      "\n### The lens-change floor: clean GT -> oil, default check, error vectors (estimate - truth) and the oil PSF's "
      "own displacement, px\n\n");
  std::printf(
      "| frame | pair | check error, full pair | check error, same scene: no motion, noise, sources, ghosts | PSF "
      "centroid shift | "
      "PSF phase slope, |k| < 0.03 | 0.03-0.08 | 0.08-0.15 | 0.15-0.25 (the sim's registration band) |\n"
      "|---|---:|---|---|---|---|---|---|---|\n");
  struct Frame {
    cv::Size size;
    int pairs;
  };
  for (const Frame f : {Frame{{512, 512}, 6}, Frame{{1024, 1024}, 2}, Frame{{6000, 4000}, 2}}) {
    std::mt19937_64 rng(1234);  // the static section's pairs: the same seeds and shifts
    std::uniform_real_distribution<double> sub(-0.6, 0.6);
    for (int i = 0; i < f.pairs; ++i) {
      sim::SimPairSpec s;
      s.size = f.size;
      s.seed = 100 + static_cast<std::uint64_t>(i);
      s.flare_lens = "oil";
      s.pose = {sub(rng), sub(rng), 0};
      const auto full = cached_pair(s);
      auto r = check_static(full.gt, full.flare, o);
      sim::SimPairSpec bare = s;
      bare.pose = {};
      bare.noise_scale = 0;
      bare.light_sources = 0;
      bare.ghosts = false;
      const auto lens_only = cached_pair(bare);
      auto rb = check_static(lens_only.gt, lens_only.flare, o);
      const cv::Mat gt_psf = luminance_psf(optics::make_psf_set(*optics::lens_preset(s.gt_lens, s.seed), {}));
      const cv::Mat fl_psf = luminance_psf(optics::make_psf_set(*optics::lens_preset(s.flare_lens, s.seed + 1), {}));
      std::printf(
          "| %dx%d | %d | %s | %s | %s | %s | %s | %s | %s |\n", f.size.width, f.size.height, i,
          r ? vec({r->dx - s.pose.dx, r->dy - s.pose.dy}).c_str() : "failed",
          rb ? vec({rb->dx, rb->dy}).c_str() : "failed", vec(centroid(fl_psf) - centroid(gt_psf)).c_str(),
          vec(phase_slope(fl_psf, gt_psf, 0, 0.03)).c_str(), vec(phase_slope(fl_psf, gt_psf, 0.03, 0.08)).c_str(),
          vec(phase_slope(fl_psf, gt_psf, 0.08, 0.15)).c_str(), vec(phase_slope(fl_psf, gt_psf, 0.15, 0.25)).c_str());
      std::fflush(stdout);
    }
  }
}

}  // namespace flarerig::bench
