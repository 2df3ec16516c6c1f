#include "daemon/analysis/psf_similarity.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

double ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  if (sa[0] <= 0 || sb[0] <= 0) return 0;
  return std::clamp(cv::mean((a - ma[0]).mul(b - mb[0]))[0] / (sa[0] * sb[0]), -1.0, 1.0);  // rounding can pass 1
}

double ee_radius(const cv::Mat& psf, double fraction) {
  const int r = psf.rows / 2;
  std::vector<double> ring(static_cast<size_t>(r * 2 + 2), 0.0);
  for (int y = 0; y < psf.rows; ++y)
    for (int x = 0; x < psf.cols; ++x) {
      const size_t k = static_cast<size_t>(std::lround(std::hypot(x - r, y - r)));
      if (k < ring.size()) ring[k] += psf.at<double>(y, x);
    }
  double total = 0;
  for (double v : ring) total += v;
  double acc = 0;
  for (size_t k = 0; k < ring.size(); ++k) {
    acc += ring[k];
    if (acc >= fraction * total) return static_cast<double>(k);
  }
  return static_cast<double>(ring.size());
}

// Structure tensor of the log PSF over the tails (EE50 .. crop edge, above the 1e-6 floor). The dominant
// gradient direction is across the streak; the streak runs perpendicular to it.
void streak_orientation(PsfPatch& p) {
  cv::Mat l, gx, gy;
  cv::log(p.psf + 1e-7, l);
  cv::Sobel(l, gx, CV_64F, 1, 0, 3);
  cv::Sobel(l, gy, CV_64F, 0, 1, 3);
  const int r = p.psf.rows / 2;
  double jxx = 0, jyy = 0, jxy = 0;
  for (int y = 1; y < p.psf.rows - 1; ++y)
    for (int x = 1; x < p.psf.cols - 1; ++x) {
      const double d = std::hypot(x - r, y - r);
      if (d < p.ee50 || d > r - 1 || p.psf.at<double>(y, x) < 1e-6) continue;
      const double a = gx.at<double>(y, x), b = gy.at<double>(y, x);
      jxx += a * a;
      jyy += b * b;
      jxy += a * b;
    }
  const double trace = jxx + jyy;
  if (!(trace > 0)) return;  // no tail above the floor: coherence 0, no orientation
  p.streak_coherence = std::clamp(std::sqrt((jxx - jyy) * (jxx - jyy) + 4 * jxy * jxy) / trace, 0.0, 1.0);
  const double gradient_deg = 0.5 * std::atan2(2 * jxy, jxx - jyy) * 180.0 / CV_PI;
  p.streak_deg = std::fmod(gradient_deg + 90.0 + 360.0, 180.0);
}

}  // namespace

Result<HdrResult> merge_hdr(const std::vector<BracketFrame>& bracket, const cv::Mat& dark, const HdrOptions& o) {
  if (bracket.empty()) return fail(ErrorCode::BadInput, "an HDR merge needs at least one frame");
  const cv::Size size = bracket[0].linear.size();
  for (const auto& f : bracket) {
    if (f.linear.size() != size || f.linear.type() != CV_32FC1)
      return fail(ErrorCode::BadInput, "bracket frames must be CV_32FC1 of one size");
    if (!(f.exposure_s > 0)) return fail(ErrorCode::BadInput, "bracket exposure times must be > 0");
  }
  cv::Mat num(size, CV_64F, cv::Scalar(0)), den(size, CV_64F, cv::Scalar(0));
  for (const auto& f : bracket) {
    for (int y = 0; y < size.height; ++y) {
      const float* v = f.linear.ptr<float>(y);
      double* n = num.ptr<double>(y);
      double* d = den.ptr<double>(y);
      for (int x = 0; x < size.width; ++x) {
        const double s = v[x];
        if (s >= o.saturation || s <= o.floor) continue;
        // Triangle weight on the value (mid-range samples are the most trustworthy), times the exposure
        // (longer exposure = more photons = less relative noise).
        const double w = std::min(s - o.floor, o.saturation - s) * f.exposure_s;
        n[x] += w * s / f.exposure_s;
        d[x] += w;
      }
    }
  }
  HdrResult r;
  r.radiance = cv::Mat(size, CV_64F, cv::Scalar(0));
  r.unresolved = cv::Mat(size, CV_8U, cv::Scalar(0));
  // A pixel clipped in every frame is "unresolved"; one below the floor everywhere is dark (0).
  const BracketFrame* shortest = &*std::min_element(
      bracket.begin(), bracket.end(), [](const auto& a, const auto& b) { return a.exposure_s < b.exposure_s; });
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const double d = den.at<double>(y, x);
      if (d > 0)
        r.radiance.at<double>(y, x) = num.at<double>(y, x) / d;
      else if (shortest->linear.at<float>(y, x) >= o.saturation) {
        r.unresolved.at<uchar>(y, x) = 255;
        r.radiance.at<double>(y, x) = o.saturation / shortest->exposure_s;  // a lower bound
      }
    }
  if (!dark.empty()) {
    cv::Mat d;
    dark.convertTo(d, CV_64F);
    r.radiance = cv::max(r.radiance - d, 0.0);
  }
  return r;
}

PsfPatch extract_psf(const HdrResult& hdr, cv::Point2d approx, int max_radius, int search_px, double energy_fraction) {
  PsfPatch p;
  const cv::Mat& img = hdr.radiance;
  const cv::Rect frame(0, 0, img.cols, img.rows);
  cv::Rect search(static_cast<int>(approx.x) - search_px, static_cast<int>(approx.y) - search_px, 2 * search_px + 1,
                  2 * search_px + 1);
  search &= frame;
  if (search.empty()) {
    p.reason = "the expected source position is outside the frame";
    return p;
  }
  double peak = 0;
  cv::Point at;
  cv::minMaxLoc(img(search), nullptr, &peak, nullptr, &at);
  at += search.tl();
  // Noise: robust spread of the frame far from the source.
  std::vector<double> v;  // background level from a subsample: the median of a few thousand pixels is plenty
  const size_t step = std::max<size_t>(1, img.total() / 4096);
  for (size_t i = 0; i < img.total(); i += step) v.push_back(img.ptr<double>()[i]);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  const double median = v[v.size() / 2];
  if (!(peak > 50 * std::max(median, 1e-12))) {
    p.reason = fmt::format("no source in the patch (peak {:.3g}, background {:.3g})", peak, median);
    return p;
  }
  // Centroid of the core (values above 10 % of the peak around the maximum).
  double sx = 0, sy = 0, sw = 0;
  for (int y = std::max(0, at.y - 6); y <= std::min(img.rows - 1, at.y + 6); ++y)
    for (int x = std::max(0, at.x - 6); x <= std::min(img.cols - 1, at.x + 6); ++x) {
      const double w = img.at<double>(y, x) - 0.1 * peak;
      if (w > 0) {
        sx += w * x;
        sy += w * y;
        sw += w;
      }
    }
  p.centroid = {sx / sw, sy / sw};
  const int cx = static_cast<int>(std::lround(p.centroid.x)), cy = static_cast<int>(std::lround(p.centroid.y));
  cv::Rect full(cx - max_radius, cy - max_radius, 2 * max_radius + 1, 2 * max_radius + 1);
  p.truncated = (full & frame) != full;
  // Crop radius from encircled energy of what is inside the frame.
  cv::Mat region = cv::Mat::zeros(full.size(), CV_64F);
  img(full & frame).copyTo(region((full & frame) - full.tl()));
  const double total = cv::sum(region)[0];
  int radius = max_radius;
  for (int r = 4; r <= max_radius; ++r) {
    const cv::Rect c(max_radius - r, max_radius - r, 2 * r + 1, 2 * r + 1);
    if (cv::sum(region(c))[0] >= energy_fraction * total) {
      radius = r;
      break;
    }
  }
  p.radius = radius;
  const cv::Rect crop(max_radius - radius, max_radius - radius, 2 * radius + 1, 2 * radius + 1);
  cv::Mat psf = region(crop).clone();
  // Centre the centroid on the middle pixel. Linear interpolation, not a DFT shift: a noisy patch with
  // a clipped core rings under a Fourier shift, and the negative lobes read as holes in the log domain.
  {
    const cv::Mat t = (cv::Mat_<double>(2, 3) << 1, 0, cx - p.centroid.x, 0, 1, cy - p.centroid.y);
    cv::Mat moved;
    cv::warpAffine(psf, moved, t, psf.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    psf = moved;
  }
  psf = cv::max(psf, 0.0);
  const double e = cv::sum(psf)[0];
  if (!(e > 0)) {
    p.reason = "empty patch after cropping";
    return p;
  }
  p.psf = psf / e;
  {
    cv::Mat un = cv::Mat::zeros(full.size(), CV_8U);
    hdr.unresolved(full & frame).copyTo(un((full & frame) - full.tl()));
    p.clipped = cv::countNonZero(un(crop)) > 0;
  }
  p.ee50 = ee_radius(p.psf, 0.5);
  p.ee80 = ee_radius(p.psf, 0.8);
  p.ee95 = ee_radius(p.psf, 0.95);
  streak_orientation(p);
  {
    // Another source in the patch: a local maximum far from the core and far brighter than any flare
    // tail (tails sit 1e-3 .. 1e-6 below the peak; a second LED or lamp is within a decade or two).
    double core = 0;
    cv::minMaxLoc(p.psf, nullptr, &core);
    cv::Mat dil;
    cv::dilate(p.psf, dil, cv::Mat::ones(5, 5, CV_8U));
    const double rmin = std::max(8.0, 4.0 * p.ee50);  // EE50, not EE80: a second source drags EE80 out to itself
    double best = 0;
    for (int y = 0; y < p.psf.rows; ++y)
      for (int x = 0; x < p.psf.cols; ++x) {
        const double here = p.psf.at<double>(y, x);
        if (here < 0.05 * core || here < dil.at<double>(y, x) || std::hypot(x - radius, y - radius) < rmin ||
            here <= best)
          continue;
        best = here;
        p.overlapping = true;
        p.other_source = p.centroid + cv::Point2d(x - radius, y - radius);
      }
  }
  p.ok = true;
  if (p.overlapping)
    p.reason = fmt::format("another source overlaps the patch at ({:.0f}, {:.0f}): the tails are mixed, not scored",
                           p.other_source.x, p.other_source.y);
  else if (p.truncated)
    p.reason = "truncated at the frame border: the tail beyond it is missing";
  else if (p.clipped)
    p.reason = "clipped in every exposure near the core: add a shorter exposure to the bracket";
  return p;
}

PsfSimilarity compare_psfs(const PsfPatch& a, const PsfPatch& b) {
  PsfSimilarity s;
  if (!a.ok || !b.ok) {
    s.reason = !a.ok ? "first PSF: " + a.reason : "second PSF: " + b.reason;
    return s;
  }
  if (a.truncated || b.truncated) {
    s.reason = "a PSF is truncated at the frame border: not scored (it is not dissimilar, it is incomplete)";
    return s;
  }
  if (a.overlapping || b.overlapping) {
    s.reason = "another source overlaps a patch: not scored (its light is not this PSF's)";
    return s;
  }
  const int r = std::min(a.radius, b.radius);
  const cv::Rect ca(a.radius - r, a.radius - r, 2 * r + 1, 2 * r + 1),
      cb(b.radius - r, b.radius - r, 2 * r + 1, 2 * r + 1);
  cv::Mat pa = a.psf(ca) / cv::sum(a.psf(ca))[0], pb = b.psf(cb) / cv::sum(b.psf(cb))[0];
  cv::Mat la, lb;
  cv::log(pa + 1e-7, la);
  cv::log(pb + 1e-7, lb);
  s.log_ncc = ncc(la, lb);
  auto magnitude = [](const cv::Mat& m) {
    cv::Mat spec, parts[2], mag;
    cv::dft(m, spec, cv::DFT_COMPLEX_OUTPUT);
    cv::split(spec, parts);
    cv::magnitude(parts[0], parts[1], mag);
    return mag;
  };
  s.spectrum = ncc(magnitude(pa), magnitude(pb));
  s.ee80_ratio = a.ee80 > 0 ? b.ee80 / a.ee80 : 0;
  s.streak_defined = a.streak_coherence >= kStreakCoherence && b.streak_coherence >= kStreakCoherence;
  if (s.streak_defined) {
    const double d = std::fmod(std::abs(a.streak_deg - b.streak_deg), 180.0);
    s.streak_angle_diff_deg = std::min(d, 180.0 - d);
  }
  s.comparable = true;
  if (a.clipped || b.clipped) s.reason = "a core is clipped in every exposure: the core is a lower bound";
  return s;
}

}  // namespace flarerig
