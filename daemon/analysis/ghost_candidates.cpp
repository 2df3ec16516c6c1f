// Difference-of-Gaussians blob search on an octave pyramid (cost independent of the ghost size), then a
// background-subtracted centroid at full resolution: a plane fitted to a ring around the blob removes the
// glare slope a ghost near its source sits on.
#include "daemon/analysis/ghost_candidates.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

constexpr double kLevelRatio = 1.41421356;  // sqrt(2): DoG scales per level
constexpr double kOctaveSigma = 1.6;        // a level runs at the coarsest octave where its sigma is still >= this
constexpr double kPyramidBlur = 0.55;       // blur pyrDown leaves, in units of that octave's pixels

double robust_sigma(const cv::Mat& d) {
  std::vector<float> v;
  const size_t step = std::max<size_t>(1, d.total() / 100000);
  const float* p = d.ptr<float>();
  for (size_t i = 0; i < d.total(); i += step) v.push_back(std::abs(p[i]));
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return 1.4826 * v[v.size() / 2];
}

struct Found {
  cv::Point2d at;  // working-resolution pixels
  double radius, snr;
};

}  // namespace

GhostCandidate refine_ghost_candidate(const cv::Mat& lum, cv::Point2d at, double radius) {
  GhostCandidate g;
  g.x_px = at.x;
  g.y_px = at.y;
  g.radius_px = radius;
  for (int iter = 0; iter < 3; ++iter) {
    const double inner = 1.5 * radius, ring_in = 1.8 * radius, ring_out = 2.6 * radius;
    const int x0 = std::max(0, static_cast<int>(std::floor(g.x_px - ring_out)));
    const int y0 = std::max(0, static_cast<int>(std::floor(g.y_px - ring_out)));
    const int x1 = std::min(lum.cols - 1, static_cast<int>(std::ceil(g.x_px + ring_out)));
    const int y1 = std::min(lum.rows - 1, static_cast<int>(std::ceil(g.y_px + ring_out)));
    if (x1 <= x0 || y1 <= y0) return g;
    // Plane a + b x + c y through the ring (least squares), in coordinates relative to the blob.
    cv::Matx33d ata = cv::Matx33d::zeros();
    cv::Vec3d atb(0, 0, 0);
    for (int y = y0; y <= y1; ++y) {
      const float* row = lum.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - g.x_px, dy = y - g.y_px, r = std::hypot(dx, dy);
        if (r < ring_in || r > ring_out) continue;
        const cv::Vec3d a(1, dx / radius, dy / radius);
        ata += a * a.t();
        atb += a * static_cast<double>(row[x]);
      }
    }
    cv::Vec3d plane(0, 0, 0);
    if (!cv::solve(cv::Mat(ata), cv::Mat(atb), cv::Mat(plane), cv::DECOMP_CHOLESKY)) return g;
    double sw = 0, sx = 0, sy = 0, sr2 = 0;
    int inside = 0;
    for (int y = y0; y <= y1; ++y) {
      const float* row = lum.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - g.x_px, dy = y - g.y_px;
        if (dx * dx + dy * dy > inner * inner) continue;
        const double w = std::max(0.0, row[x] - (plane[0] + plane[1] * dx / radius + plane[2] * dy / radius));
        sw += w;
        sx += w * x;
        sy += w * y;
        sr2 += w * (dx * dx + dy * dy);
        ++inside;
      }
    }
    if (!(sw > 0)) return g;
    g.x_px = sx / sw;
    g.y_px = sy / sw;
    g.energy = sw;
    g.contrast = sw / std::max(1, inside);
    // A uniform disc has <r^2> = R^2 / 2; the measured radius follows the blob, within the search's bounds.
    if (iter < 2) radius = std::clamp(std::sqrt(2.0 * sr2 / sw), 0.7 * radius, 1.4 * radius);
    g.radius_px = radius;
  }
  return g;
}

namespace {

// High-pass energy of a straight step edge blurred by sigma_e, through (1 - Gaussian(sigma_h)), per unit
// of edge length and contrast squared: the integral of (Phi(x / sigma_e) - Phi(x / sqrt(sigma_e^2 +
// sigma_h^2)))^2 dx (numerically).
double step_energy(double sigma_e, double sigma_h) {
  const double s2 = std::sqrt(sigma_e * sigma_e + sigma_h * sigma_h);
  double sum = 0;
  const double dx = 0.01;
  for (double x = -40; x <= 40; x += dx) {
    const double d = 0.5 * (std::erf(x / (sigma_e * std::numbers::sqrt2)) - std::erf(x / (s2 * std::numbers::sqrt2)));
    sum += d * d * dx;
  }
  return sum;
}

// The edge blur sigma_e whose energy ratio E(sigma_e, 1 px) / E(sigma_e, 2 px) is `ratio` (0.5 for a
// perfect step, falling towards 1/16 as the edge softens): shape, size and contrast cancel in it.
double edge_blur_of_ratio(double ratio) {
  static const std::vector<std::pair<double, double>> table = [] {
    std::vector<std::pair<double, double>> t;
    for (double se = 0.2; se <= 8.0; se *= 1.05) t.push_back({se, step_energy(se, 1.0) / step_energy(se, 2.0)});
    return t;
  }();
  if (!(ratio < table.front().second)) return table.front().first;
  for (size_t i = 1; i < table.size(); ++i)
    if (ratio >= table[i].second) {
      const auto& [s0, r0] = table[i - 1];
      const auto& [s1, r1] = table[i];
      return s0 + (s1 - s0) * (r0 - ratio) / (r0 - r1);
    }
  return table.back().first;
}

}  // namespace

void measure_edge_sharpness(const cv::Mat& lum, GhostCandidate& g, double max_sharp_blur_px) {
  const double radius = std::max(2.0, g.radius_px);
  const double ring_in = 1.8 * radius, ring_out = 2.6 * radius;
  const cv::Rect box =
      cv::Rect(static_cast<int>(std::floor(g.x_px - ring_out)) - 6, static_cast<int>(std::floor(g.y_px - ring_out)) - 6,
               static_cast<int>(2 * ring_out) + 13, static_cast<int>(2 * ring_out) + 13) &
      cv::Rect(0, 0, lum.cols, lum.rows);
  g.edge_blur_px = std::numeric_limits<double>::infinity();
  g.sharp_edged = false;
  if (box.width < 8 || box.height < 8) return;
  const cv::Mat patch = lum(box);
  // High-pass energy at two scales (the frame minus its 1 px and its 2 px Gaussian blur) in three zones:
  // the interior (r <= 0.4 R) and the surround carry noise and texture only, the edge zone (0.5-1.5 R)
  // the edge's own energy too. The noise there is the mean of the two (the blob's shot noise lies
  // between its interior's and its surround's).
  double e[2] = {0, 0}, noise[2] = {0, 0};
  int edge_n = 0, in_n = 0, ring_n = 0;
  double in_sum[2] = {0, 0}, ring_sum[2] = {0, 0};
  cv::Mat hf[2];
  for (int s = 0; s < 2; ++s) {
    cv::Mat blurred;
    cv::GaussianBlur(patch, blurred, cv::Size(), 1.0 + s, 1.0 + s, cv::BORDER_REFLECT);
    hf[s] = patch - blurred;
  }
  for (int y = 0; y < patch.rows; ++y)
    for (int x = 0; x < patch.cols; ++x) {
      const double r = std::hypot(box.x + x - g.x_px, box.y + y - g.y_px);
      const int zone = r <= 0.4 * radius                          ? 0
                       : (r >= 0.5 * radius && r <= 1.5 * radius) ? 1
                       : (r >= ring_in && r <= ring_out)          ? 2
                                                                  : -1;
      if (zone < 0) continue;
      (zone == 0 ? in_n : zone == 1 ? edge_n : ring_n)++;
      for (int s = 0; s < 2; ++s) {
        const double v = hf[s].at<float>(y, x);
        (zone == 0 ? in_sum[s] : zone == 1 ? e[s] : ring_sum[s]) += v * v;
      }
    }
  if (edge_n < 8 || ring_n < 8) return;
  double sigma[2];
  for (int s = 0; s < 2; ++s) {
    const double ring_mean = ring_sum[s] / ring_n;
    // A small blob's interior is all edge (the 2 px high-pass reaches ~4 px in): the surround alone then.
    noise[s] = in_n >= 3 && radius >= 10 ? 0.5 * (in_sum[s] / in_n + ring_mean) : ring_mean;
    e[s] -= edge_n * noise[s];
    // High-passed noise is correlated over a few px: about a sixth (1 px) / a twentieth (2 px) of the samples are independent.
    sigma[s] =
        noise[s] * edge_n * std::sqrt(2.0 * (s == 0 ? 6.0 : 20.0) / edge_n + 2.0 / std::max(1, in_n) + 2.0 / ring_n);
  }
  if (!(e[0] > 2 * sigma[0]) || !(e[1] > 2 * sigma[1]))
    return;  // no edge above the noise: not measurable, not called sharp
  const double ratio = e[0] / e[1];
  const double ratio_sigma = ratio * std::hypot(sigma[0] / e[0], sigma[1] / e[1]);
  g.edge_sharpness = ratio;
  g.edge_sharpness_sigma = ratio_sigma;
  g.edge_blur_px = edge_blur_of_ratio(ratio);
  // Sharp-edged only when even the softest edge the noise allows (ratio - 2 sigma) is sharper than the limit.
  g.sharp_edged = edge_blur_of_ratio(ratio - 2 * ratio_sigma) < max_sharp_blur_px;
}

std::vector<GhostCandidate> find_ghost_candidates(const cv::Mat& lum, const std::vector<LightSource>& sources,
                                                  const GhostCandidateOptions& o, const cv::Mat& detect) {
  std::vector<GhostCandidate> out;
  if (lum.empty()) return out;
  const cv::Mat& searched = detect.empty() || detect.size() != lum.size() ? lum : detect;
  const int long_side = std::max(lum.cols, lum.rows);
  const double scale = long_side > o.max_working_side ? static_cast<double>(o.max_working_side) / long_side : 1.0;
  cv::Mat work = searched;
  if (scale < 1.0) cv::resize(searched, work, cv::Size(), scale, scale, cv::INTER_AREA);
  const double s_min = std::max(1.0, o.min_radius_px * scale / std::numbers::sqrt2);
  const double s_max = std::max(s_min, o.max_radius_px * scale / std::numbers::sqrt2);
  std::vector<cv::Mat> pyramid{work};
  std::vector<Found> found;
  for (double sigma = s_min; sigma <= s_max * 1.001; sigma *= kLevelRatio) {
    int octave = 0;
    while (sigma / (1 << (octave + 1)) >= kOctaveSigma && std::min(pyramid.back().cols, pyramid.back().rows) > 32) {
      ++octave;
      if (static_cast<int>(pyramid.size()) <= octave) {
        cv::Mat next;
        cv::pyrDown(pyramid.back(), next);
        pyramid.push_back(next);
      }
    }
    const cv::Mat& img = pyramid[static_cast<size_t>(octave)];
    const double f = 1 << octave;
    const double pre = octave > 0 ? kPyramidBlur : 0.0;
    const double s1 = std::sqrt(std::max(0.25, std::pow(sigma / f, 2) - pre * pre));
    const double s2 = std::sqrt(std::max(0.25, std::pow(sigma * kLevelRatio / f, 2) - pre * pre));
    cv::Mat b1, b2;
    cv::GaussianBlur(img, b1, cv::Size(), s1, s1, cv::BORDER_REFLECT);
    cv::GaussianBlur(img, b2, cv::Size(), s2, s2, cv::BORDER_REFLECT);
    const cv::Mat d = b1 - b2;
    const double global_noise = robust_sigma(d);
    if (!(global_noise > 0)) continue;
    // The noise is local: a city's facades and windows make the detector's response far noisier than the
    // sky's, and a ghost over the sky must be judged against the sky. Robust sigma per tile (at least
    // 128 full-resolution px, 24 of this level's), never below a fifth of the frame's.
    const int tile = std::max(24, static_cast<int>(std::lround(128.0 / f)));
    const int tiles_x = std::max(1, d.cols / tile), tiles_y = std::max(1, d.rows / tile);
    cv::Mat noise_of_tile(tiles_y, tiles_x, CV_64F);
    for (int ty = 0; ty < tiles_y; ++ty)
      for (int tx = 0; tx < tiles_x; ++tx) {
        const cv::Rect r(tx * d.cols / tiles_x, ty * d.rows / tiles_y,
                         (tx + 1) * d.cols / tiles_x - tx * d.cols / tiles_x,
                         (ty + 1) * d.rows / tiles_y - ty * d.rows / tiles_y);
        const cv::Mat sub = d(r).clone();
        noise_of_tile.at<double>(ty, tx) = std::max(0.2 * global_noise, robust_sigma(sub));
      }
    cv::Mat peaks;
    cv::dilate(d, peaks, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
    const int border = 2;
    for (int y = border; y < d.rows - border; ++y) {
      const float* dr = d.ptr<float>(y);
      const float* pr = peaks.ptr<float>(y);
      const int ty = std::min(tiles_y - 1, y * tiles_y / d.rows);
      for (int x = border; x < d.cols - border; ++x) {
        if (!(dr[x] > 0) || dr[x] < pr[x]) continue;
        const double noise = noise_of_tile.at<double>(ty, std::min(tiles_x - 1, x * tiles_x / d.cols));
        if (dr[x] > o.min_snr * noise)
          found.push_back({{(x + 0.5) * f - 0.5, (y + 0.5) * f - 0.5}, std::numbers::sqrt2 * sigma, dr[x] / noise});
      }
    }
  }
  // One blob across scales: the strongest response wins, weaker ones overlapping it are the same blob.
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) { return a.snr > b.snr; });
  std::vector<Found> kept;
  for (const auto& c : found) {
    bool source = false;
    const cv::Point2d full = c.at * (1.0 / scale);
    for (const auto& s : sources) {
      const double rs = std::sqrt(s.area_px / std::numbers::pi);
      if (std::hypot(full.x - s.x_px, full.y - s.y_px) < 2 * rs + o.source_clearance_px + 0.5 * c.radius / scale)
        source = true;
    }
    if (source) continue;
    bool duplicate = false;
    for (const auto& k : kept)
      if (std::hypot(c.at.x - k.at.x, c.at.y - k.at.y) < 0.6 * std::max(c.radius, k.radius) &&
          std::max(c.radius, k.radius) <
              2.1 * std::min(c.radius, k.radius))  // within two scale levels: a ghost on a lit window is its own blob
        duplicate = true;
    if (!duplicate) kept.push_back(c);
    if (static_cast<int>(kept.size()) >= o.max_candidates) break;
  }
  // Refined centroids of one blob found at several scales or offsets converge: keep the strongest.
  for (const auto& c : kept) {
    GhostCandidate g = refine_ghost_candidate(lum, c.at * (1.0 / scale), c.radius / scale);
    g.snr = c.snr;
    if (!(g.energy > 0)) continue;
    measure_edge_sharpness(lum, g, o.max_sharp_blur_px);
    bool same = false;
    for (const auto& k : out) {
      const double d = std::hypot(g.x_px - k.x_px, g.y_px - k.y_px), big = std::max(g.radius_px, k.radius_px),
                   small = std::min(g.radius_px, k.radius_px);
      // Of one size and converged together: one blob. A smaller, weaker blob inside a stronger large one
      // is a part of it (a flat ghost disc answers at smaller scales too) -- unless far smaller (a ghost in
      // a facade's large-scale response). A large weak blob around a strong small one is its own (a ghost
      // over a lit window).
      if (d < 0.5 * big && big < 2.1 * small) same = true;
      if (g.radius_px < k.radius_px && k.radius_px <= 4 * g.radius_px && d < 0.8 * k.radius_px) same = true;
    }
    if (!same) out.push_back(g);
  }
  return out;
}

}  // namespace flarerig
