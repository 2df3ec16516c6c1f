// Difference-of-Gaussians blob search on an octave pyramid (cost independent of the ghost size), then a
// background-subtracted centroid at full resolution: a plane fitted to a ring around the blob removes the
// glare slope a ghost near its source sits on.
#include "daemon/analysis/ghost_candidates.h"

#include <algorithm>
#include <cmath>
#include <numbers>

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
        sw += w; sx += w * x; sy += w * y; sr2 += w * (dx * dx + dy * dy);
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

std::vector<GhostCandidate> find_ghost_candidates(const cv::Mat& lum, const std::vector<LightSource>& sources, const GhostCandidateOptions& o) {
  std::vector<GhostCandidate> out;
  if (lum.empty()) return out;
  const int long_side = std::max(lum.cols, lum.rows);
  const double scale = long_side > o.max_working_side ? static_cast<double>(o.max_working_side) / long_side : 1.0;
  cv::Mat work = lum;
  if (scale < 1.0) cv::resize(lum, work, cv::Size(), scale, scale, cv::INTER_AREA);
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
    const double noise = robust_sigma(d);
    if (!(noise > 0)) continue;
    cv::Mat peaks;
    cv::dilate(d, peaks, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
    const float threshold = static_cast<float>(o.min_snr * noise);
    const int border = 2;
    for (int y = border; y < d.rows - border; ++y) {
      const float* dr = d.ptr<float>(y);
      const float* pr = peaks.ptr<float>(y);
      for (int x = border; x < d.cols - border; ++x)
        if (dr[x] > threshold && dr[x] >= pr[x])
          found.push_back({{(x + 0.5) * f - 0.5, (y + 0.5) * f - 0.5}, std::numbers::sqrt2 * sigma, dr[x] / noise});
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
      if (std::hypot(full.x - s.x_px, full.y - s.y_px) < 2 * rs + o.source_clearance_px + 0.5 * c.radius / scale) source = true;
    }
    if (source) continue;
    bool duplicate = false;
    for (const auto& k : kept)
      if (std::hypot(c.at.x - k.at.x, c.at.y - k.at.y) < 0.6 * std::max(c.radius, k.radius) &&
          std::max(c.radius, k.radius) < 2.1 * std::min(c.radius, k.radius))  // within two scale levels: a ghost on a lit window is its own blob
        duplicate = true;
    if (!duplicate) kept.push_back(c);
    if (static_cast<int>(kept.size()) >= o.max_candidates) break;
  }
  // Refined centroids of one blob found at several scales or offsets converge: keep the strongest.
  for (const auto& c : kept) {
    GhostCandidate g = refine_ghost_candidate(lum, c.at * (1.0 / scale), c.radius / scale);
    g.snr = c.snr;
    if (!(g.energy > 0)) continue;
    bool same = false;
    for (const auto& o : out)
      if (std::hypot(g.x_px - o.x_px, g.y_px - o.y_px) < 0.5 * std::max(g.radius_px, o.radius_px)) same = true;
    if (!same) out.push_back(g);
  }
  return out;
}

}  // namespace flarerig
