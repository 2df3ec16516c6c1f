// Heatmap rendering: nearest-position cells coloured on a data-scaled viridis bar, contrasting labels, axes.
#include "daemon/analysis/psf_heatmap.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

const cv::Scalar kText(235, 235, 235), kNotScored(90, 90, 90), kBackground(32, 32, 32);
constexpr int kLeft = 64, kTop = 46, kBottom = 62, kRight = 130;

// 1, 2, 2.5 or 5 x 10^k: about `ticks` steps over `range`.
double nice_step(double range, int ticks) {
  const double raw = range / ticks, decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * decade >= raw) return m * decade;
  return 10 * decade;
}

cv::Vec3b viridis(double t) {
  static const cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8U), c;
    for (int i = 0; i < 256; ++i) ramp.at<uchar>(0, i) = static_cast<uchar>(i);
    cv::applyColorMap(ramp, c, cv::COLORMAP_VIRIDIS);
    return c;
  }();
  return lut.at<cv::Vec3b>(0, cv::saturate_cast<uchar>(std::clamp(t, 0.0, 1.0) * 255.0));
}

// Black on light cells, white on dark ones.
cv::Scalar contrasting(cv::Vec3b bgr) {
  const double luminance = 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2];
  return luminance > 128 ? cv::Scalar(0, 0, 0) : cv::Scalar(255, 255, 255);
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double size, cv::Scalar colour = kText) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, colour, 1, cv::LINE_AA);
}

cv::Point2d map_point(const cv::Mat& h, cv::Point2d p) {
  std::vector<cv::Point2d> in{p}, out;
  cv::perspectiveTransform(in, out, h);
  return out[0];
}

void draw_axes(Heatmap& m, cv::Size frame, const cv::Mat& plate_mm_to_px) {
  const cv::Mat px_to_mm = plate_mm_to_px.empty() ? cv::Mat() : cv::Mat(plate_mm_to_px.inv());
  const double step = nice_step(std::max(frame.width, frame.height), 6);
  const cv::Rect& p = m.plot;
  for (double x = 0; x <= frame.width; x += step) {
    const int u = p.x + static_cast<int>(std::lround(x * m.zoom));
    cv::line(m.image, {u, p.br().y}, {u, p.br().y + 5}, kText);
    text(m.image, fmt::format("{:g}", x), {u - 12, p.br().y + 18}, 0.4);
    if (!px_to_mm.empty())
      text(m.image, fmt::format("{:.1f}", map_point(px_to_mm, {x, frame.height / 2.0}).x), {u - 12, p.br().y + 34},
           0.35);
  }
  for (double y = 0; y <= frame.height; y += step) {
    const int v = p.y + static_cast<int>(std::lround(y * m.zoom));
    cv::line(m.image, {p.x - 5, v}, {p.x, v}, kText);
    text(m.image, fmt::format("{:g}", y), {p.x - 40, v + 4}, 0.4);
    if (!px_to_mm.empty())
      text(m.image, fmt::format("{:.1f}", map_point(px_to_mm, {frame.width / 2.0, y}).y), {p.x - 40, v + 16}, 0.33);
  }
  text(m.image, px_to_mm.empty() ? "x px" : "x px (plate x mm below, at the centre row)",
       {p.x, p.br().y + (px_to_mm.empty() ? 36 : 52)}, 0.4);
  text(m.image, "y px", {p.x - 40, p.y - 10}, 0.4);
  cv::rectangle(m.image, p, kText, 1);
}

void draw_colour_bar(Heatmap& m, const HeatmapScale& s, std::optional<double> minimum) {
  const int x0 = m.plot.br().x + 16, w = 16, y0 = m.plot.y + 20, h = std::max(60, m.plot.height - 40);
  for (int y = 0; y < h; ++y)
    cv::line(m.image, {x0, y0 + y}, {x0 + w - 1, y0 + y}, cv::Scalar(viridis(1.0 - y / (h - 1.0))));
  cv::rectangle(m.image, cv::Rect(x0, y0, w, h), kText, 1);
  auto y_of = [&](double v) { return y0 + static_cast<int>(std::lround((s.high - v) / (s.high - s.low) * (h - 1))); };
  const double step = nice_step(s.high - s.low, 4);
  for (double v = std::ceil(s.low / step) * step; v <= s.high + 1e-12; v += step) {
    cv::line(m.image, {x0 + w, y_of(v)}, {x0 + w + 4, y_of(v)}, kText);
    text(m.image, fmt::format("{:.4f}", v), {x0 + w + 7, y_of(v) + 4}, 0.35);
  }
  text(m.image, "log-NCC", {x0 - 4, y0 - 8}, 0.4);
  if (minimum) {
    const int y = y_of(*minimum);
    const std::vector<cv::Point> tri{{x0 - 2, y}, {x0 - 10, y - 5}, {x0 - 10, y + 5}};
    cv::fillConvexPoly(m.image, tri, cv::Scalar(60, 60, 255), cv::LINE_AA);
    cv::line(m.image, {x0, y}, {x0 + w, y}, cv::Scalar(60, 60, 255), 2);
    text(m.image, fmt::format("min {:.4f}", *minimum), {x0 - 8, y0 + h + 16}, 0.35, cv::Scalar(110, 110, 255));
  }
  text(m.image, "grey: not scored", {x0 - 8, y0 + h + 32}, 0.35);
}

}  // namespace

HeatmapScale heatmap_scale_for(const std::vector<HeatmapPoint>& points) {
  std::vector<double> v;
  for (const auto& p : points)
    if (p.score && !p.reference) v.push_back(*p.score);
  if (v.empty())
    for (const auto& p : points)
      if (p.score) v.push_back(*p.score);
  if (v.empty()) return {};
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  const double span = std::max(*hi - *lo, 1e-4), pad = 0.05 * span, mid = (*hi + *lo) / 2;
  return {mid - span / 2 - pad, mid + span / 2 + pad};
}

Heatmap render_similarity_heatmap(const std::vector<HeatmapPoint>& points, cv::Size frame,
                                  const cv::Mat& plate_mm_to_px, const std::optional<HeatmapRadius>& radius) {
  Heatmap m;
  m.zoom = std::min(1.0, 800.0 / frame.width);
  const cv::Size hs(static_cast<int>(frame.width * m.zoom), static_cast<int>(frame.height * m.zoom));
  m.plot = cv::Rect(kLeft, kTop, hs.width, hs.height);
  m.image = cv::Mat(hs.height + kTop + kBottom, hs.width + kLeft + kRight, CV_8UC3, kBackground);
  const HeatmapScale s = heatmap_scale_for(points);
  // Every pixel takes the colour of its nearest source position, filled at 1/4 size (cells are large).
  const cv::Size small(std::max(1, hs.width / 4), std::max(1, hs.height / 4));
  cv::Mat cells(small, CV_8UC3);
  const double fx = static_cast<double>(frame.width) / small.width,
               fy = static_cast<double>(frame.height) / small.height;
  for (int y = 0; y < small.height; ++y)
    for (int x = 0; x < small.width; ++x) {
      size_t best = 0;
      double bd = 1e300;
      for (size_t i = 0; i < points.size(); ++i)
        if (const double d = std::hypot(points[i].at_px.x - (x + 0.5) * fx, points[i].at_px.y - (y + 0.5) * fy);
            d < bd) {
          bd = d;
          best = i;
        }
      const auto& score = points.empty() ? std::nullopt : points[best].score;
      cells.at<cv::Vec3b>(y, x) = score ? viridis((*score - s.low) / (s.high - s.low)) : cv::Vec3b(90, 90, 90);
    }
  cv::Mat plot;
  cv::resize(cells, plot, hs, 0, 0, cv::INTER_NEAREST);
  plot.copyTo(m.image(m.plot));
  if (radius) {
    // Inside the circle the similarity stays >= the threshold: sources there share one flare template.
    const cv::Point c(m.plot.x + static_cast<int>(radius->centre_px.x * m.zoom),
                      m.plot.y + static_cast<int>(radius->centre_px.y * m.zoom));
    cv::Mat layer = m.image.clone();
    const int r = static_cast<int>(std::lround(radius->radius_px * m.zoom));
    if (radius->bound) {  // a bound: dashed, the radius lies somewhere inside
      for (int a = 0; a < 360; a += 12)
        cv::ellipse(layer, c, {r, r}, 0, a, a + 6, cv::Scalar(60, 60, 255), 2, cv::LINE_AA);
    } else {
      cv::circle(layer, c, r, cv::Scalar(60, 60, 255), 2, cv::LINE_AA);
    }
    layer(m.plot).copyTo(m.image(m.plot));  // clipped to the plot
    text(m.image,
         radius->bound
             ? fmt::format("dashed red circle: below {:.2f} already at the nearest point, {:.0f} px: radius < {:.0f} "
                           "px (grid too coarse)",
                           radius->threshold, radius->radius_px, radius->radius_px)
             : fmt::format("red circle: similarity >= {:.2f} within {:.0f} px", radius->threshold, radius->radius_px),
         {90, 36}, 0.4, cv::Scalar(110, 110, 255));
  }
  std::optional<double> minimum;
  for (const auto& p : points) {
    if (p.score && !p.reference) minimum = minimum ? std::min(*minimum, *p.score) : *p.score;
    const cv::Point at(m.plot.x + static_cast<int>(p.at_px.x * m.zoom),
                       m.plot.y + static_cast<int>(p.at_px.y * m.zoom));
    if (!m.plot.contains(at)) continue;
    const cv::Scalar ink = contrasting(m.image.at<cv::Vec3b>(at));
    cv::circle(m.image, at, 4, ink, p.reference ? cv::FILLED : 1, cv::LINE_AA);
    const int width = cv::getTextSize(p.label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, nullptr).width;
    // Scores go above right of their point; the reference's (longer) word below it, centred, where it
    // cannot run into the score of the next point on its row.
    const cv::Point label_at = p.reference                        ? at + cv::Point(-width / 2, 20)
                               : at.x + 8 + width < m.plot.br().x ? at + cv::Point(8, -6)
                                                                  : at + cv::Point(-8 - width, -6);
    cv::putText(m.image, p.label, label_at, cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  }
  text(m.image, "log-PSF similarity to the reference (filled dot); colours scaled to the scores", {8, 18}, 0.5);
  draw_axes(m, frame, plate_mm_to_px);
  draw_colour_bar(m, s, minimum);
  return m;
}

}  // namespace flarerig
