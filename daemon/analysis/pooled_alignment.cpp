// Gauss-Newton over the blocks' summed normal equations, Tukey weights on each block's score test, and
// the cluster-robust sandwich covariance at the solution.
#include "daemon/analysis/pooled_alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/core/utility.hpp>

#include "daemon/analysis/alignment_block.h"

namespace flarerig {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The blocks: a grid inside the filter margin; under a pixel budget a spatially even subset (every k-th
// block, staggered by row), so the rotation keeps its lever arm and no texture-based choice biases sigma.
std::vector<cv::Rect> block_grid(cv::Size frame, int block, int margin, long long max_pixels) {
  std::vector<cv::Rect> all;
  const int nx = (frame.width - 2 * margin) / block, ny = (frame.height - 2 * margin) / block;
  if (nx < 1 || ny < 1) return all;
  const int ox = (frame.width - nx * block) / 2, oy = (frame.height - ny * block) / 2;
  const long long total = static_cast<long long>(nx) * ny * block * block;
  const int keep_every =
      max_pixels > 0 && total > max_pixels ? static_cast<int>((total + max_pixels - 1) / max_pixels) : 1;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      if ((i + j * 3) % keep_every == 0) all.emplace_back(ox + i * block, oy + j * block, block, block);
  return all;
}

bool positive_definite(const cv::Matx33d& m, int n) {
  cv::Matx33d a = m;
  if (n == 2) {
    a(2, 2) = 1;
    a(0, 2) = a(1, 2) = a(2, 0) = a(2, 1) = 0;
  }
  cv::Vec3d ev;
  cv::eigen(a, ev);
  return ev[2] > 1e-12 * std::max(1.0, ev[0]);
}

// Inverse of the leading n x n part (n = 2: translation only), zero elsewhere.
cv::Matx33d inverse_n(const cv::Matx33d& m, int n) {
  if (n == 3) return m.inv(cv::DECOMP_CHOLESKY);
  const cv::Matx22d t(m(0, 0), m(0, 1), m(1, 0), m(1, 1));
  const cv::Matx22d i = t.inv(cv::DECOMP_CHOLESKY);
  cv::Matx33d out = cv::Matx33d::zeros();
  out(0, 0) = i(0, 0);
  out(0, 1) = i(0, 1);
  out(1, 0) = i(1, 0);
  out(1, 1) = i(1, 1);
  return out;
}

// Student-t widening of a sandwich covariance from few clusters: (t_0.975 at dof / 1.96)^2. A sandwich from
// a handful of blocks is itself uncertain (clustered standard errors want many clusters).
double few_cluster_widening(int dof) {
  static const double t975[] = {12.71, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086};
  if (dof < 1) return std::numeric_limits<double>::infinity();
  const double t = dof <= 20 ? t975[dof - 1] : 1.96 + 2.4 / dof;
  return (t / 1.96) * (t / 1.96);
}

double largest_translation_eigen(const cv::Matx33d& c) {
  const double a = c(0, 0), b = c(0, 1), d = c(1, 1);
  return 0.5 * (a + d) + std::sqrt(0.25 * (a - d) * (a - d) + b * b);
}

}  // namespace

PooledAlignment align_pooled(const PooledAlignmentInput& in) {
  PooledAlignment out;
  const BandGains gains = band_gains(in.band);
  const std::vector<cv::Rect> rects = block_grid(in.gt.size(), in.block, gains.margin, in.max_pixels);
  std::vector<BlockFit> blocks(rects.size());
  std::vector<char> usable(rects.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(rects.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i)
      usable[static_cast<size_t>(i)] =
          blocks[static_cast<size_t>(i)].prepare_gt(in, rects[static_cast<size_t>(i)], gains);
  });
  out.blocks_total = static_cast<int>(rects.size());
  BlockMotion m;
  m.centre = cv::Point2d((in.gt.cols - 1) / 2.0, (in.gt.rows - 1) / 2.0);
  m.lever = std::max(1.0, 0.5 * std::hypot(in.gt.cols, in.gt.rows));
  m.t = in.start;
  m.theta = in.start_theta;
  int n_blocks = 0;
  for (char u : usable) n_blocks += u;
  const int n = in.with_rotation && n_blocks >= 6 ? 3 : 2;
  if (n_blocks < 1) return out;
  if (n == 2) m.theta = 0;  // no rotation to fit: none is applied either

  std::vector<BlockNormalEquations> eq(blocks.size());
  std::vector<double> robust(blocks.size(), 1.0);
  std::vector<char> prepared(blocks.size(), 0);
  bool converged = false;
  cv::Matx33d bread = cv::Matx33d::zeros();
  for (int it = 0; it < in.max_iterations && !converged; ++it) {
    cv::parallel_for_(cv::Range(0, static_cast<int>(blocks.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const auto k = static_cast<size_t>(i);
        if (!usable[k]) continue;
        if (!prepared[k]) {
          blocks[k].prepare_flare(in, m, gains);
          prepared[k] = 1;
        }
        eq[k] = blocks[k].accumulate(in, m, gains);
        if (!eq[k].ok) {  // the motion left the crop: read the flare again around where the block is now
          blocks[k].prepare_flare(in, m, gains);
          eq[k] = blocks[k].accumulate(in, m, gains);
        }
      }
    });
    // Blocks where the flare frame holds structure the GT does not (streaks, a halo's speckle) measure
    // the flare, not the camera: out, once and for all, after the first look.
    if (it == 0)
      for (size_t k = 0; k < blocks.size(); ++k) {
        if (!usable[k] || !eq[k].ok) continue;
        const double excess = eq[k].flare_energy - eq[k].gt_energy;
        if (excess > std::max(eq[k].gt_energy, 4.0 * std::sqrt(2.0 * static_cast<double>(eq[k].pixels)))) usable[k] = 0;
      }
    // Robust weights from each block's score test against the current motion (after the first step):
    // q = s^T H^-1 s is ~chi2(2) for a block that agrees, scaled by the median so a misjudged noise level
    // does not make every block an outlier.
    if (it >= 1 && it <= 3) {  // then frozen: re-weighting every step can flip between two block sets
      std::vector<double> q(blocks.size(), -1), qs;
      for (size_t k = 0; k < blocks.size(); ++k) {
        if (!usable[k] || !eq[k].ok) continue;
        const cv::Matx33d hc = eq[k].h - eq[k].h_noise;
        const cv::Matx33d hb = positive_definite(hc, 2) ? hc : eq[k].h;
        if (!positive_definite(hb, 2)) {
          q[k] = 0;
          continue;
        }
        const cv::Matx33d hi = inverse_n(hb, 2);
        q[k] = (eq[k].score.t() * hi * eq[k].score)[0];
        qs.push_back(q[k]);
      }
      double scale = 1;
      if (!qs.empty()) {
        std::nth_element(qs.begin(), qs.begin() + static_cast<long>(qs.size() / 2), qs.end());
        scale = std::max(1.0, qs[qs.size() / 2] / 1.386);  // the median of chi2(2)
      }
      constexpr double c2 = 4.685 * 4.685;
      for (size_t k = 0; k < blocks.size(); ++k) {
        if (q[k] < 0) {
          robust[k] = 0;
          continue;
        }
        const double u = q[k] / scale / c2;
        robust[k] = u < 1 ? (1 - u) * (1 - u) : 0;
      }
    }
    cv::Matx33d h = cv::Matx33d::zeros();
    cv::Vec3d g(0, 0, 0);
    for (size_t k = 0; k < blocks.size(); ++k) {
      if (!usable[k] || !eq[k].ok) continue;
      h += robust[k] * (eq[k].h - eq[k].h_noise);
      g += robust[k] * eq[k].score;
    }
    // The noise-corrected Hessian gives the right step (the noisy gradient's energy would shrink it). When
    // it is not positive definite, the band holds no more gradient energy than its noise: nothing to measure.
    if (!positive_definite(h, n)) {
      out.noise_limited = true;
      return out;
    }
    bread = inverse_n(h, n);
    cv::Vec3d d = -(bread * g);
    // A step never jumps more than half a pixel (translation, or rotation at the lever arm): the linearisation
    // holds within about a pixel of the band, and an ill-conditioned first step must not leave it.
    const double longest = std::max(std::hypot(d[0], d[1]), std::abs(d[2]));
    if (longest > 0.5) d *= 0.5 / longest;
    m.t.x += d[0];
    m.t.y += d[1];
    if (n == 3) m.theta += d[2] / m.lever;
    out.iterations = it + 1;
    converged = it >= 2 && std::hypot(d[0], d[1]) < 1e-3 && std::abs(n == 3 ? d[2] : 0.0) < 1e-3;
    if (std::hypot(m.t.x - in.start.x, m.t.y - in.start.y) > in.max_travel_px) return out;  // diverged
  }

  // The covariance at the solution: cluster-robust sandwich over the blocks, and the bound of the pixels.
  cv::Matx33d meat = cv::Matx33d::zeros(), info = cv::Matx33d::zeros();
  double chi2 = 0, pixels = 0;
  std::vector<double> fractions;
  for (size_t k = 0; k < blocks.size(); ++k) {
    if (!usable[k] || !eq[k].ok) continue;
    info += blocks[k].crb_information();
    const double w = robust[k];
    AlignmentBlock b;
    b.rect = blocks[k].rect;
    b.robust_weight = w;
    const double tr = eq[k].h(0, 0) + eq[k].h(1, 1);
    b.signal_fraction = tr > 0 ? std::clamp(1.0 - (eq[k].h_noise(0, 0) + eq[k].h_noise(1, 1)) / tr, 0.0, 1.0) : 0.0;
    const cv::Point2d at(b.rect.x + b.rect.width / 2.0 - m.centre.x, b.rect.y + b.rect.height / 2.0 - m.centre.y);
    const double c = std::cos(m.theta), s = std::sin(m.theta);
    b.shift = cv::Point2d(c * at.x - s * at.y - at.x + m.t.x, s * at.x + c * at.y - at.y + m.t.y);
    const cv::Matx33d hc = eq[k].h - eq[k].h_noise;
    if (positive_definite(hc, 2)) {
      const cv::Vec3d local = -(inverse_n(hc, 2) * eq[k].score);
      b.shift += cv::Point2d(local[0], local[1]);
    }
    out.blocks.push_back(b);
    if (w <= 0) continue;
    meat += (w * w) * (eq[k].score * eq[k].score.t());
    chi2 += w * eq[k].chi2;
    pixels += w * static_cast<double>(eq[k].pixels);
    out.pixels_used += eq[k].pixels;
    ++out.blocks_used;
    fractions.push_back(b.signal_fraction);
  }
  // Fewer than 8 agreeing blocks: too few independent looks for a covariance to stand by (and for the
  // robust weights to have told a ghost or a bent region from the scene).
  if (out.blocks_used < std::max(8, n + 2)) return out;
  if (!converged) {
    out.noise_limited = true;
    return out;
  }  // still walking after max_iterations: no answer
  const double dof = out.blocks_used > n ? static_cast<double>(out.blocks_used) / (out.blocks_used - n) : kInf;
  const cv::Matx33d sandwich = (bread * meat * bread) * (dof * few_cluster_widening(out.blocks_used - n));
  cv::Matx33d crb = cv::Matx33d::all(kInf);
  const bool bounded = positive_definite(info, n);
  if (bounded) crb = inverse_n(info, n);
  out.valid = true;
  out.tx = m.t.x;
  out.ty = m.t.y;
  out.theta = n == 3 ? m.theta : 0.0;
  out.crb_tx = std::sqrt(crb(0, 0));
  out.crb_ty = std::sqrt(crb(1, 1));
  out.crb_theta = n == 3 && bounded ? std::sqrt(crb(2, 2)) / m.lever : kInf;
  out.crb_translation = bounded ? std::sqrt(largest_translation_eigen(crb)) : kInf;
  out.sigma_tx = std::max(std::sqrt(sandwich(0, 0)), out.crb_tx);
  out.sigma_ty = std::max(std::sqrt(sandwich(1, 1)), out.crb_ty);
  out.sigma_theta = n == 3 ? std::max(std::sqrt(sandwich(2, 2)) / m.lever, out.crb_theta) : kInf;
  out.sigma_translation = std::max(std::sqrt(largest_translation_eigen(sandwich)), out.crb_translation);
  out.chi2_per_pixel = pixels > 0 ? chi2 / pixels : 0;
  std::nth_element(fractions.begin(), fractions.begin() + static_cast<long>(fractions.size() / 2), fractions.end());
  out.signal_fraction = fractions[fractions.size() / 2];
  out.converged = converged;
  return out;
}

}  // namespace flarerig
