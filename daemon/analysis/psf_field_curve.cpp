// Similarity against field distance: the threshold radius, the footprint-overlap fit, d, the picture.
#include "daemon/analysis/psf_field_curve.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

struct LinearFit {
  double floor = 1, amplitude = 0, sse = 0;
};

// Least squares of sim = floor + A shape(r / r0) at a fixed r0 (A >= 0).
LinearFit fit_at(const std::vector<std::pair<double, double>>& pts, double r0) {
  double n = 0, so = 0, sy = 0, soo = 0, soy = 0;
  for (const auto& [r, y] : pts) {
    const double o = field_similarity_shape(r / r0);
    n += 1;
    so += o;
    sy += y;
    soo += o * o;
    soy += o * y;
  }
  LinearFit f;
  const double det = n * soo - so * so;
  if (det > 1e-12) {
    f.amplitude = std::max(0.0, (n * soy - so * sy) / det);
    f.floor = (sy - f.amplitude * so) / n;
  } else {
    f.floor = sy / n;
  }
  for (const auto& [r, y] : pts) {
    const double e = y - f.floor - f.amplitude * field_similarity_shape(r / r0);
    f.sse += e * e;
  }
  return f;
}

}  // namespace

double footprint_overlap(double x) {
  x = std::abs(x);
  if (x >= 1) return 0;
  return 2 / std::numbers::pi * (std::acos(x) - x * std::sqrt(1 - x * x));
}

double field_similarity_shape(double x) { return std::pow(footprint_overlap(x), kFieldShapeExponent); }

double FieldFit::model(double r) const {
  return declines && r0_px ? floor + amplitude * field_similarity_shape(r / *r0_px) : 1.0;
}

FieldFit fit_field_similarity(std::vector<std::pair<double, double>> pts, int frame_width, const FieldFitOptions& o,
                              std::vector<std::pair<double, double>> pairs) {
  FieldFit f;
  f.threshold = o.threshold;
  std::sort(pts.begin(), pts.end());
  f.curve = pts;
  f.pixel_pitch_mm = o.pixel_pitch_mm.value_or(36.0 / std::max(1, frame_width));
  f.pitch_assumed = !o.pixel_pitch_mm;
  // The radius: the first crossing below the threshold walking outwards, interpolated from the last
  // measured point above it. When the nearest point is already below, nothing measured the crossing (a
  // line from the reference's own 1 at distance 0 would invent it): the radius is a bound, below that point.
  double prev_r = 0, prev_s = 1;
  bool above_measured = false;
  for (const auto& [r, s] : pts) {
    if (s < o.threshold) {
      if (!above_measured) f.radius_is_bound = true;
      f.radius_px = !above_measured ? r
                    : prev_s > s    ? prev_r + (r - prev_r) * (prev_s - o.threshold) / (prev_s - s)
                                    : r;
      break;
    }
    prev_r = r;
    prev_s = s;
    above_measured = true;
  }
  if (f.radius_px) f.radius_mm = *f.radius_px * f.pixel_pitch_mm;
  if (pts.size() < 3) {
    f.note = "fewer than 3 scored points besides the reference: no fit";
    return f;
  }
  // The shape is fitted to every pair of points when given (each pair's footprints are another two
  // patches of the same glass: the reference's own patch does not decide d), else to the curve.
  std::vector<std::pair<double, double>>& data = pairs.size() >= pts.size() ? pairs : pts;
  std::sort(data.begin(), data.end());
  f.fit_samples = data.size();
  f.fit_on_pairs = &data == &pairs;
  const double rmin = data.front().first, rmax = data.back().first;
  // r0 on a log grid from a quarter of the nearest distance to 50x the farthest, then refined.
  double best_r0 = 0;
  LinearFit best;
  best.sse = 1e300;
  const double lo = std::log(std::max(1.0, 0.25 * rmin)), hi = std::log(50 * rmax);
  for (int i = 0; i <= 400; ++i) {
    const double r0 = std::exp(lo + (hi - lo) * i / 400.0);
    const LinearFit lf = fit_at(data, r0);
    if (lf.sse < best.sse) {
      best = lf;
      best_r0 = r0;
    }
  }
  for (double step = best_r0 * 0.02; step > best_r0 * 1e-5; step /= 2)
    for (double r0 : {best_r0 - step, best_r0 + step})
      if (const LinearFit lf = fit_at(data, r0); r0 > 0 && lf.sse < best.sse) {
        best = lf;
        best_r0 = r0;
      }
  f.floor = best.floor;
  f.amplitude = best.amplitude;
  f.rms = std::sqrt(best.sse / static_cast<double>(data.size()));
  // A decline is what the fit explains inside the measured distances; below 0.002 it is the noise floor
  // of a shift-invariant lens (0.999x everywhere).
  const double explained =
      best.amplitude * (field_similarity_shape(rmin / best_r0) - field_similarity_shape(rmax / best_r0));
  f.declines = explained > 0.002;
  double mean = 0;
  for (const auto& pt : data) mean += pt.second / static_cast<double>(data.size());
  // Flat but well below the reference's 1: the footprints had parted before the nearest point. The knee
  // is at most the nearest distance, so d is at least what that gives.
  const bool parted_early = !f.declines && 1 - mean > 0.01;
  if (parted_early) {
    f.declines = true;
    f.floor = mean;
    f.amplitude = 0;
    best_r0 = rmin;
  }
  if (!f.declines) {
    f.shift_px_per_deg = 0.0;
    f.note = fmt::format(
        "no decline with field distance (at most {:.4f} over {:.0f}..{:.0f} px): the footprint does not move "
        "measurably, "
        "the contamination sits on the stop",
        explained, rmin, rmax);
  } else {
    f.r0_px = best_r0;
    f.knee_observed = best_r0 <= rmax;
    if (o.focal_length_mm && *o.focal_length_mm > 0) {
      // Footprint radii per image px: 2 / r0 (the footprints part at one diameter); image px per degree
      // near the axis: f tan(1 deg) / pitch.
      const double px_per_deg = *o.focal_length_mm * std::tan(std::numbers::pi / 180) / f.pixel_pitch_mm;
      f.shift_px_per_deg = 2.0 / best_r0 * px_per_deg * o.pupil_px_per_radius;
      if (o.f_number && *o.f_number > 0)
        f.fitted_d_mm = (*o.focal_length_mm / *o.f_number) * *o.focal_length_mm / (best_r0 * f.pixel_pitch_mm);
    }
    if (parted_early) {
      f.knee_observed = false;
      f.note = fmt::format(
          "flat at {:.4f} from the nearest point ({:.0f} px) on: the footprints had parted before it, d is a lower "
          "bound",
          mean, rmin);
    } else
      f.note = f.knee_observed
                   ? fmt::format("the footprints of two sources part at {:.0f} px apart (similarity {:.4f} beyond)",
                                 best_r0, best.floor)
                   : fmt::format(
                         "the similarity still falls at the edge of the measured field ({:.0f} px): d extrapolated "
                         "from the curve's start",
                         rmax);
    f.note += f.fit_on_pairs ? fmt::format("; fitted on {} pairs of points", f.fit_samples)
                             : fmt::format("; fitted on the curve ({} points)", f.fit_samples);
  }
  // Where the fitted curve crosses the threshold, walking out from the reference (an estimate between points).
  if (f.declines && f.r0_px && f.model(0) >= o.threshold) {
    double lo = 0, hi = std::max(rmax, *f.r0_px);
    if (f.model(hi) < o.threshold) {
      for (int i = 0; i < 60; ++i) (f.model((lo + hi) / 2) >= o.threshold ? lo : hi) = (lo + hi) / 2;
      f.fit_radius_px = (lo + hi) / 2;
    }
  }
  if (f.radius_px) {
    f.flagged = true;
    const double lowest =
        std::min_element(pts.begin(), pts.end(), [](auto& a, auto& b) { return a.second < b.second; })->second;
    if (f.radius_is_bound)
      f.flag = fmt::format(
          "similarity is below {:.2f} already at the nearest point, {:.0f} px from the reference (lowest {:.4f}): the "
          "radius is "
          "< {:.0f} px and the grid is too coarse here to measure it{}. Add points within {:.0f} px of the reference "
          "(a finer "
          "--grid, a smaller --span / --span-y, or --points) for a measured radius",
          o.threshold, *f.radius_px, lowest, *f.radius_px,
          f.fit_radius_px ? fmt::format(" (the fit crosses {:.2f} near {:.0f} px)", o.threshold, *f.fit_radius_px) : "",
          *f.radius_px);
    else
      f.flag = fmt::format(
          "similarity falls below {:.2f} at {:.0f} px from the reference (lowest {:.4f}): sources farther apart "
          "than that do not share one flare template",
          o.threshold, *f.radius_px, lowest);
  }
  if (!o.f_number && f.declines) f.note += "; no f-number: d not fitted";
  if (!o.focal_length_mm && f.declines) f.note += "; no focal length: no shift per degree";
  return f;
}

nlohmann::json FieldFit::to_json() const {
  auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  nlohmann::json c = nlohmann::json::array();
  for (const auto& [r, s] : curve) c.push_back({r, s});
  return {{"threshold", threshold},
          {"radius_px", opt(radius_px)},
          {"radius_mm", opt(radius_mm)},
          {"radius_is_bound", radius_is_bound},
          {"fit_radius_px", opt(fit_radius_px)},
          {"shift_px_per_deg", opt(shift_px_per_deg)},
          {"fitted_d_mm", opt(fitted_d_mm)},
          {"curve", c},
          {"declines", declines},
          {"knee_px", opt(r0_px)},
          {"knee_observed", knee_observed},
          {"floor", declines ? nlohmann::json(floor) : nlohmann::json(nullptr)},
          {"fit_rms", rms},
          {"fit_samples", fit_samples},
          {"fit_on_pairs", fit_on_pairs},
          {"pixel_pitch_mm", pixel_pitch_mm},
          {"pixel_pitch_assumed", pitch_assumed},
          {"flagged", flagged},
          {"flag", flagged ? nlohmann::json(flag) : nlohmann::json(nullptr)},
          {"note", note}};
}

cv::Mat render_field_curve(const FieldFit& f) {
  const int w = 720, h = 420, left = 70, right = 20, top = 40, bottom = 50;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(32, 32, 32));
  const cv::Scalar text(235, 235, 235), grid(70, 70, 70);
  double rmax = 1, smin = std::min(f.threshold, 1.0) - 0.01;
  for (const auto& [r, s] : f.curve) {
    rmax = std::max(rmax, r);
    smin = std::min(smin, s);
  }
  rmax *= 1.05;
  smin = std::max(-1.0, smin - 0.1 * (1 - smin));
  const cv::Rect plot(left, top, w - left - right, h - top - bottom);
  auto X = [&](double r) { return plot.x + static_cast<int>(std::lround(r / rmax * plot.width)); };
  auto Y = [&](double s) { return plot.y + static_cast<int>(std::lround((1.0 - s) / (1.0 - smin) * plot.height)); };
  auto put = [&](const std::string& s, cv::Point at, double size, cv::Scalar c) {
    cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, c, 1, cv::LINE_AA);
  };
  for (int i = 0; i <= 5; ++i) {
    const double s = smin + (1 - smin) * i / 5.0, r = rmax * i / 5.0;
    cv::line(img, {plot.x, Y(s)}, {plot.br().x, Y(s)}, grid);
    put(fmt::format("{:.3f}", s), {4, Y(s) + 4}, 0.38, text);
    cv::line(img, {X(r), plot.y}, {X(r), plot.br().y}, grid);
    put(fmt::format("{:.0f}", r), {X(r) - 12, plot.br().y + 16}, 0.38, text);
  }
  cv::rectangle(img, plot, text);
  put("distance from the reference, px", {plot.x + plot.width / 2 - 110, h - 12}, 0.42, text);
  put("log-PSF similarity to the reference against field distance", {8, 18}, 0.5, text);
  cv::line(img, {plot.x, Y(f.threshold)}, {plot.br().x, Y(f.threshold)}, cv::Scalar(60, 160, 255), 1, cv::LINE_AA);
  put(fmt::format("threshold {:.2f}", f.threshold), {plot.br().x - 120, Y(f.threshold) - 5}, 0.38,
      cv::Scalar(60, 160, 255));
  if (f.declines) {
    std::vector<cv::Point> line;
    for (int i = 0; i <= 200; ++i) line.push_back({X(rmax * i / 200.0), Y(f.model(rmax * i / 200.0))});
    cv::polylines(img, line, false, cv::Scalar(120, 220, 120), 1, cv::LINE_AA);
    // Top right: a declining curve leaves it empty, and no radius line crosses it.
    const std::string note = fmt::format("fit: footprints part at {:.0f} px{}", *f.r0_px,
                                         f.fitted_d_mm ? fmt::format(", d = {:.1f} mm", *f.fitted_d_mm) : "");
    const int width = cv::getTextSize(note, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, nullptr).width;
    put(note, {plot.br().x - width - 8, plot.y + 34}, 0.4, cv::Scalar(120, 220, 120));
  }
  if (f.radius_px && f.radius_is_bound) {
    // A bound, not a measurement: dashed at the nearest point, the side the radius lies on shaded.
    for (int y = plot.y; y < plot.br().y; y += 12)
      cv::line(img, {X(*f.radius_px), y}, {X(*f.radius_px), std::min(y + 6, plot.br().y)}, cv::Scalar(60, 60, 255), 2,
               cv::LINE_AA);
    cv::Mat shade = img.clone();
    cv::rectangle(shade, cv::Rect(cv::Point(plot.x, plot.y), cv::Point(X(*f.radius_px), plot.br().y)),
                  cv::Scalar(60, 60, 160), cv::FILLED);
    cv::addWeighted(shade, 0.18, img, 0.82, 0, img);
    put(fmt::format("radius < {:.0f} px (no point closer)", *f.radius_px), {X(*f.radius_px) + 4, plot.y + 14}, 0.4,
        cv::Scalar(110, 110, 255));
    if (f.fit_radius_px) {
      cv::drawMarker(img, {X(*f.fit_radius_px), Y(f.threshold)}, cv::Scalar(120, 220, 120), cv::MARKER_TILTED_CROSS, 10,
                     2, cv::LINE_AA);
      put(fmt::format("fit: ~{:.0f} px", *f.fit_radius_px), {X(*f.fit_radius_px) + 6, Y(f.threshold) + 16}, 0.38,
          cv::Scalar(120, 220, 120));
    }
  } else if (f.radius_px) {
    cv::line(img, {X(*f.radius_px), plot.y}, {X(*f.radius_px), plot.br().y}, cv::Scalar(60, 60, 255), 2, cv::LINE_AA);
    put(fmt::format("radius {:.0f} px", *f.radius_px), {X(*f.radius_px) + 4, plot.y + 14}, 0.4,
        cv::Scalar(110, 110, 255));
  }
  for (const auto& [r, s] : f.curve) cv::circle(img, {X(r), Y(s)}, 3, text, cv::FILLED, cv::LINE_AA);
  return img;
}

}  // namespace flarerig
