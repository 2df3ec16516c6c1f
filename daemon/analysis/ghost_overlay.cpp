// Drawing only: what ghost_analysis found, on a gamma-encoded copy of the frame.
#include "daemon/analysis/ghost_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>

namespace flarerig {
namespace {

const cv::Scalar kPalette[] = {{60, 220, 255}, {255, 160, 60}, {120, 255, 120}, {255, 90, 255},
                               {80, 80, 255},  {255, 255, 90}, {200, 140, 255}, {90, 200, 160}};

cv::Scalar colour_of(int source) { return kPalette[static_cast<size_t>(source) % std::size(kPalette)]; }

const cv::Scalar kFamilyPalette[] = {{255, 255, 255}, {0, 255, 255}, {255, 255, 0},
                                     {255, 0, 255},   {0, 165, 255}, {180, 255, 180}};
cv::Scalar family_colour(int family) { return kFamilyPalette[static_cast<size_t>(family) % std::size(kFamilyPalette)]; }

void put_text(cv::Mat& img, const std::string& text, cv::Point org, double ui, int thick, const cv::Scalar& colour) {
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, 0.45 * ui, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, 0.45 * ui, colour, thick, cv::LINE_AA);
}

cv::Mat tone_map(const cv::Mat& linear) {
  cv::Mat bgr;
  if (linear.channels() == 1)
    cv::cvtColor(linear, bgr, cv::COLOR_GRAY2BGR);
  else
    linear.convertTo(bgr, CV_32FC3);
  // Night frames are dark: stretch so the 99th percentile of the luminance is mid-grey, then gamma 1/2.2.
  cv::Mat lum;
  cv::cvtColor(bgr, lum, cv::COLOR_BGR2GRAY);
  std::vector<float> v(lum.begin<float>(), lum.end<float>());
  const size_t idx = v.size() * 99 / 100;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(idx), v.end());
  const double p99 = std::max(1e-6, static_cast<double>(v[idx]));
  cv::Mat scaled = bgr * (0.5 / p99);
  cv::max(scaled, 0.0, scaled);
  cv::min(scaled, 1.0, scaled);
  cv::pow(scaled, 1.0 / 2.2, scaled);
  cv::Mat out;
  scaled.convertTo(out, CV_8UC3, 255.0);
  return out;
}

// The line through a and b, clipped to the frame.
void draw_full_line(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& colour) {
  cv::Point2d d = b - a;
  const double len = cv::norm(d);
  if (len < 1e-9) return;
  d *= (2.0 * (img.cols + img.rows)) / len;
  cv::Point p1(cv::Point2d(a - d)), p2(cv::Point2d(a + d));
  if (cv::clipLine(img.size(), p1, p2)) cv::line(img, p1, p2, colour, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat render_ghost_overlay(const cv::Mat& linear, const GhostAnalysis& a) {
  cv::Mat img = tone_map(linear);
  const double ui = std::max(1.0, std::max(img.cols, img.rows) / 1200.0);  // line widths and text grow with the frame
  const int thick = static_cast<int>(std::lround(ui));
  const auto& fit = a.fit;
  std::vector<bool> explained(a.candidates.size(), false);
  for (const auto& g : fit.ghosts) explained[static_cast<size_t>(g.candidate)] = true;
  for (size_t j = 0; j < a.candidates.size(); ++j) {
    if (explained[j]) continue;
    const auto& c = a.candidates[j];
    // Unexplained candidates grey; sharp-edged scene blobs (windows), which the model was not given, dark red.
    cv::circle(img, cv::Point2d(c.x_px, c.y_px), static_cast<int>(std::lround(c.radius_px)),
               c.sharp_edged ? cv::Scalar(40, 40, 150) : cv::Scalar(140, 140, 140), thick, cv::LINE_AA);
  }
  if (fit.constraint != CentreConstraint::None)
    for (size_t i = 0; i < a.sources.size(); ++i) {
      const cv::Point2d s(a.sources[i].x_px, a.sources[i].y_px);
      if (fit.constraint == CentreConstraint::Line)
        draw_full_line(img, s, s + fit.line_direction, colour_of(static_cast<int>(i)));
      else
        draw_full_line(img, s, fit.centre, colour_of(static_cast<int>(i)));
    }
  for (size_t i = 0; i < a.sources.size(); ++i) {
    const auto& s = a.sources[i];
    cv::drawMarker(img, cv::Point2d(s.x_px, s.y_px), colour_of(static_cast<int>(i)), cv::MARKER_DIAMOND,
                   static_cast<int>(14 * ui), thick + 1);
  }
  // Ghosts: the circle in their source's colour, the label "F<family> k" in their family's colour, so one
  // lens ratio reads the same across sources.
  for (const auto& g : fit.ghosts) {
    const auto& c = a.candidates[static_cast<size_t>(g.candidate)];
    const cv::Scalar colour = colour_of(g.source);
    cv::circle(img, cv::Point2d(c.x_px, c.y_px), static_cast<int>(std::lround(c.radius_px)), colour, thick + 1,
               cv::LINE_AA);
    char label[48];
    if (g.family >= 0)
      std::snprintf(label, sizeof label, "F%d k %.2f", g.family + 1, fit.families[static_cast<size_t>(g.family)].k);
    else
      std::snprintf(label, sizeof label, "k %.2f", g.k);
    const cv::Scalar label_colour = g.family >= 0 ? family_colour(g.family) : colour;
    cv::putText(img, label, cv::Point2d(c.x_px + c.radius_px + 3, c.y_px), cv::FONT_HERSHEY_SIMPLEX, 0.4 * ui,
                label_colour, thick, cv::LINE_AA);
  }
  if (fit.constraint != CentreConstraint::None)
    cv::drawMarker(img, fit.centre, cv::Scalar(255, 255, 255), cv::MARKER_CROSS, static_cast<int>(24 * ui), thick + 1);
  const cv::Point2d mid((a.size.width - 1) / 2.0, (a.size.height - 1) / 2.0);
  cv::drawMarker(img, mid, cv::Scalar(110, 110, 110), cv::MARKER_TILTED_CROSS, static_cast<int>(10 * ui), thick);
  char text[300];
  if (fit.constraint == CentreConstraint::Point)
    std::snprintf(text, sizeof text,
                  "centre %+.1f %+.1f px from the frame centre (1-sigma %.2f px)   %d ghosts, %d of %d candidates "
                  "unexplained, %d scene blobs",
                  fit.centre.x - mid.x, fit.centre.y - mid.y, fit.centre_sigma_px, fit.explained, fit.unexplained,
                  fit.candidates_considered, a.scene_blobs);
  else
    std::snprintf(text, sizeof text, "%zu ghosts of %zu candidates   %s", fit.ghosts.size(), a.candidates.size(),
                  fit.note.c_str());
  int line = 1;
  put_text(img, text, cv::Point(static_cast<int>(8 * ui), static_cast<int>(20 * ui * line++)), ui, thick,
           cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < fit.families.size(); ++i) {
    const auto& f = fit.families[i];
    std::snprintf(text, sizeof text, "F%zu  k %+.3f +- %.3f   %d ghosts of %d sources", i + 1, f.k, f.sigma_k, f.ghosts,
                  f.sources);
    put_text(img, text, cv::Point(static_cast<int>(8 * ui), static_cast<int>(20 * ui * line++)), ui, thick,
             family_colour(static_cast<int>(i)));
  }
  if (fit.constraint == CentreConstraint::Point && fit.weak)
    put_text(img, "WEAK: " + fit.note, cv::Point(static_cast<int>(8 * ui), static_cast<int>(20 * ui * line++)), ui,
             thick, cv::Scalar(80, 80, 255));
  return img;
}

}  // namespace flarerig
