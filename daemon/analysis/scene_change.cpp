// Per-cell normalised gradient correlation, judged against what noise alone would allow.
#include "daemon/analysis/scene_change.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/subpixel_shift.h"

namespace flarerig {
namespace {

// Gradients of a band-passed image: fine structure stays, smooth haze goes.
void bandpass_gradients(const cv::Mat& lum, double sigma, cv::Mat& gx, cv::Mat& gy) {
  cv::Mat fine, coarse;
  cv::GaussianBlur(lum, fine, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
  cv::GaussianBlur(lum, coarse, cv::Size(), 4 * sigma + 3, 4 * sigma + 3, cv::BORDER_REFLECT);
  cv::Mat band = fine - coarse;
  cv::Sobel(band, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(band, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
}

// Robust per-pixel noise energy of a gradient pair: MAD of both components over the usable pixels.
double noise_energy(const cv::Mat& gx, const cv::Mat& gy, const cv::Mat& ignore) {
  std::vector<float> v;
  const int step = std::max<int>(1, static_cast<int>(gx.total() / 200000));
  for (size_t i = 0; i < gx.total(); i += step) {
    if (ignore.ptr<uchar>()[i]) continue;
    v.push_back(std::abs(gx.ptr<float>()[i]));
    v.push_back(std::abs(gy.ptr<float>()[i]));
  }
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  const double s = 1.4826 * v[v.size() / 2];
  return 2 * s * s;
}

}  // namespace

SceneChange detect_scene_change(const SceneChangeInput& in) {
  SceneChange out;
  const cv::Point2d c((in.gt.cols - 1) / 2.0, (in.gt.rows - 1) / 2.0);
  // Map GT pixel x to flare pixel T(x) = R (x - c) + c + t; warp the flare into GT coordinates.
  const double ca = std::cos(in.theta), sa = std::sin(in.theta);
  cv::Mat m =
      (cv::Mat_<double>(2, 3) << ca, -sa, c.x - ca * c.x + sa * c.y + in.dx, sa, ca, c.y - sa * c.x - ca * c.y + in.dy);
  cv::Mat fl, fl_ignore;
  cv::warpAffine(in.flare, fl, m, in.gt.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  cv::warpAffine(in.flare_ignore, fl_ignore, m, in.gt.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, 255);
  cv::Mat ignore = in.gt_ignore | fl_ignore;
  cv::dilate(ignore, ignore, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9)));
  const int border = static_cast<int>(std::ceil(std::hypot(in.dx, in.dy))) + 6;
  ignore(cv::Rect(0, 0, ignore.cols, std::min(border, ignore.rows))).setTo(255);
  ignore(cv::Rect(0, std::max(0, ignore.rows - border), ignore.cols, std::min(border, ignore.rows))).setTo(255);
  ignore(cv::Rect(0, 0, std::min(border, ignore.cols), ignore.rows)).setTo(255);
  ignore(cv::Rect(std::max(0, ignore.cols - border), 0, std::min(border, ignore.cols), ignore.rows)).setTo(255);

  cv::Mat ax, ay, bx, by;
  bandpass_gradients(in.gt, in.smooth_sigma, ax, ay);
  bandpass_gradients(fl, in.smooth_sigma, bx, by);
  const double na = noise_energy(ax, ay, ignore), nb = noise_energy(bx, by, ignore);

  const int cs = in.cell;
  const int gw = in.gt.cols / cs, gh = in.gt.rows / cs;
  cv::Mat changed(gh, gw, CV_8U, cv::Scalar(0));
  for (int gy = 0; gy < gh; ++gy)
    for (int gx = 0; gx < gw; ++gx) {
      double sab = 0, saa = 0, sbb = 0, jxx = 0, jxy = 0, jyy = 0, la = 0, lb = 0;
      int n = 0;
      for (int y = gy * cs; y < (gy + 1) * cs; ++y) {
        const uchar* ig = ignore.ptr<uchar>(y);
        const float *pax = ax.ptr<float>(y), *pay = ay.ptr<float>(y), *pbx = bx.ptr<float>(y), *pby = by.ptr<float>(y);
        for (int x = gx * cs; x < (gx + 1) * cs; ++x) {
          if (ig[x]) continue;
          sab += pax[x] * pbx[x] + pay[x] * pby[x];
          saa += pax[x] * pax[x] + pay[x] * pay[x];
          sbb += pbx[x] * pbx[x] + pby[x] * pby[x];
          // Structure tensor of what the flare frame has beyond the GT.
          const double dxv = pbx[x] - pax[x], dyv = pby[x] - pay[x];
          jxx += dxv * dxv;
          jxy += dxv * dyv;
          jyy += dyv * dyv;
          la += in.gt.ptr<float>(y)[x];
          lb += fl.ptr<float>(y)[x];
          ++n;
        }
      }
      if (n < cs * cs / 2) continue;
      const double ea = saa / n, eb = sbb / n;
      // Signal fraction of each cell's gradient energy; noise alone gives ~0.
      const double ra = ea > 0 ? std::max(0.0, 1.0 - na / ea) : 0, rb = eb > 0 ? std::max(0.0, 1.0 - nb / eb) : 0;
      ++out.cells_compared;
      // How much of the GT's structure the flare frame still carries (its contrast may be lower: T ~ 0.8).
      const double retained = saa > 0 ? sab / saa : 0;
      const bool lost = ra > 0.6 && retained < 0.3 * ra;
      bool appeared = (ra < 0.15 && rb > 0.85) || (rb < 0.15 && ra > 0.85);
      if (appeared && ra < 0.15) {
        // New structure where the flare frame got brighter, inside a source's halo: glare speckle.
        const cv::Point2d centre((gx + 0.5) * cs, (gy + 0.5) * cs);
        for (size_t k = 0; k < in.sources.size() && k < in.halo_radius.size(); ++k)
          if (lb > 1.05 * la &&
              std::hypot(centre.x - in.sources[k].x, centre.y - in.sources[k].y) < in.halo_radius[k]) {
            appeared = false;
            break;
          }
      }
      if (appeared && ra < 0.15 && !in.sources.empty()) {
        // New structure on a flat area: a streak if it is a line pointing at a light source.
        const double tr = jxx + jyy, det = jxx * jyy - jxy * jxy;
        const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
        const double l1 = tr / 2 + disc, l2 = tr / 2 - disc;
        const double coherence = l1 + l2 > 0 ? (l1 - l2) / (l1 + l2) : 0;
        const double gdir = 0.5 * std::atan2(2 * jxy, jxx - jyy);  // dominant gradient direction
        const cv::Point2d centre((gx + 0.5) * cs, (gy + 0.5) * cs);
        for (const auto& s : in.sources) {
          const cv::Point2d radial = centre - s;
          const double rn = std::hypot(radial.x, radial.y);
          if (rn < 1) continue;
          // A radial line has its gradient perpendicular to the radial direction.
          const double along = std::abs(std::cos(gdir) * radial.x + std::sin(gdir) * radial.y) / rn;
          if (coherence > 0.5 && along < 0.2) {
            appeared = false;
            break;
          }
        }
      }
      if (lost || appeared) changed.at<uchar>(gy, gx) = 255;
    }
  // Isolated cells are noise: keep changes that span at least 3 connected cells.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(changed, labels, stats, centroids, 8, CV_32S);
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < 3) continue;
    out.cells_changed += area;
    out.regions.emplace_back(stats.at<int>(i, cv::CC_STAT_LEFT) * cs, stats.at<int>(i, cv::CC_STAT_TOP) * cs,
                             stats.at<int>(i, cv::CC_STAT_WIDTH) * cs, stats.at<int>(i, cv::CC_STAT_HEIGHT) * cs);
  }
  out.changed_fraction = out.cells_compared ? static_cast<double>(out.cells_changed) / out.cells_compared : 0;
  out.changed = out.cells_changed >= 3 && out.changed_fraction >= 0.004;
  return out;
}

}  // namespace flarerig
