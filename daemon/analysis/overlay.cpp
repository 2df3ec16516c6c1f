// Overlay rendering: asinh tone mapping of a signed difference so both faint and bright changes show.
#include "daemon/analysis/overlay.h"

#include <cmath>
#include <fmt/format.h>
#include <numbers>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

const cv::Scalar kUsed(80, 230, 80), kOutlier(255, 80, 255), kNoPeak(150, 150, 150), kFlare(0, 230, 255),
    kChanged(40, 40, 255);

// 1, 2 or 5 x 10^k so that the largest shift draws about `target_px` long (a 0.02 px shift must be seen).
double arrow_scale(const std::vector<TileMeasurement>& tiles, double target_px) {
  double largest = 0;
  for (const auto& t : tiles)
    if (t.verdict != TileVerdict::NoPeak) largest = std::max(largest, std::hypot(t.shift.x, t.shift.y));
  if (largest <= 1e-9) return 100;
  const double raw = std::clamp(target_px / largest, 1.0, 1e4);
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * decade <= raw) return m * decade;
  return decade;
}

void draw_tiles(cv::Mat& out, const std::vector<TileMeasurement>& tiles, double scale, int thick) {
  for (const auto& t : tiles) {
    const cv::Scalar colour = t.verdict == TileVerdict::Used      ? kUsed
                              : t.verdict == TileVerdict::Outlier ? kOutlier
                                                                  : kNoPeak;
    cv::rectangle(out, t.rect, colour, t.verdict == TileVerdict::NoPeak ? 1 : thick, cv::LINE_AA);
    if (t.verdict == TileVerdict::NoPeak) continue;
    const cv::Point2d c(t.rect.x + t.rect.width / 2.0, t.rect.y + t.rect.height / 2.0);
    const cv::Point2d tip = c + t.shift * scale;
    cv::circle(out, c, thick + 1, colour, cv::FILLED, cv::LINE_AA);
    if (cv::norm(tip - c) >= 2)
      cv::arrowedLine(out, c, tip, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA, 0, 0.25);  // dark outline
    if (cv::norm(tip - c) >= 2) cv::arrowedLine(out, c, tip, colour, thick, cv::LINE_AA, 0, 0.25);
  }
}

// Bottom-left box: what each colour means, the tile counts and the arrow scale.
void draw_legend(cv::Mat& out, const StaticCheckResult& r, double scale, double font, int thick) {
  int used = 0, outliers = 0, no_peak = 0;
  for (const auto& t : r.tiles)
    (t.verdict == TileVerdict::Used ? used : t.verdict == TileVerdict::Outlier ? outliers : no_peak)++;
  const std::vector<std::pair<cv::Scalar, std::string>> rows = {
      {kUsed, fmt::format("block used in the fit ({}), arrow = its own shift x{:g}", used, scale)},
      {kOutlier, fmt::format("block rejected: disagrees with the fit ({})", outliers)},
      {kNoPeak, fmt::format("block with no signal above its noise ({})", no_peak)},
      {kFlare, "flare region (ignored)"},
      {kChanged, fmt::format("scene change ({} region(s))", r.changed_regions.size())},
      {cv::Scalar(40, 150, 255), "orange: light the flare frame adds"},
      {cv::Scalar(255, 220, 60), "cyan: light it lost"}};
  const double f = font * 0.75;
  const int line_h = static_cast<int>(22 * f) + 4, sw = static_cast<int>(14 * f) + 2;
  int width = 0;
  for (const auto& [_, text] : rows)
    width = std::max(width, cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, f, thick, nullptr).width);
  const cv::Rect box(0, out.rows - line_h * static_cast<int>(rows.size()) - 10, std::min(out.cols, width + sw + 24),
                     line_h * static_cast<int>(rows.size()) + 10);
  cv::Mat roi = out(box & cv::Rect(0, 0, out.cols, out.rows));
  roi *= 0.25;  // darken, keep a hint of the picture
  for (size_t i = 0; i < rows.size(); ++i) {
    const int y = box.y + 6 + line_h * static_cast<int>(i);
    cv::rectangle(out, cv::Rect(8, y + 2, sw, sw), rows[i].first, cv::FILLED);
    cv::putText(out, rows[i].second, cv::Point(8 + sw + 8, y + sw), cv::FONT_HERSHEY_SIMPLEX, f,
                cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  }
}

}  // namespace

cv::Mat render_static_overlay(const cv::Mat& gt_img, const cv::Mat& flare_img, const StaticCheckResult& r) {
  cv::Mat gt = to_luminance(gt_img), fl = to_luminance(flare_img);
  const cv::Point2d c((gt.cols - 1) / 2.0, (gt.rows - 1) / 2.0);
  const double th = r.rotation_deg * std::numbers::pi / 180.0, ca = std::cos(th), sa = std::sin(th);
  cv::Mat m =
      (cv::Mat_<double>(2, 3) << ca, -sa, c.x - ca * c.x + sa * c.y + r.dx, sa, ca, c.y - sa * c.x - ca * c.y + r.dy);
  cv::Mat aligned;
  cv::warpAffine(fl, aligned, m, gt.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  cv::Mat diff = aligned - gt;
  cv::Scalar mean, sd;
  cv::meanStdDev(cv::abs(diff), mean, sd);
  const double k = 1.0 / std::max(1e-6, 2.0 * mean[0] + 1e-4);
  cv::Mat base;
  {
    double mx = 0;
    cv::minMaxLoc(gt, nullptr, &mx);
    cv::Mat g;
    gt.convertTo(g, CV_32F, 1.0 / std::max(mx, 1e-9));
    cv::pow(cv::max(g, 0.0), 1.0 / 4.0, g);  // strong gamma: night scenes are dark
    g.convertTo(base, CV_8U, 90.0);
  }
  cv::Mat out(gt.size(), CV_8UC3);
  for (int y = 0; y < gt.rows; ++y) {
    const float* d = diff.ptr<float>(y);
    const uchar* b = base.ptr<uchar>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < gt.cols; ++x) {
      const double v = std::asinh(k * d[x]) / std::asinh(k * 0.5 + 1.0);
      const double a = std::clamp(std::abs(v), 0.0, 1.0);
      const cv::Vec3d tint = v > 0 ? cv::Vec3d(40, 150, 255) : cv::Vec3d(255, 220, 60);  // BGR orange / cyan
      o[x] = cv::Vec3b(cv::saturate_cast<uchar>(b[x] * (1 - a) + tint[0] * a),
                       cv::saturate_cast<uchar>(b[x] * (1 - a) + tint[1] * a),
                       cv::saturate_cast<uchar>(b[x] * (1 - a) + tint[2] * a));
    }
  }
  if (!r.flare_mask.empty()) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(r.flare_mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(out, contours, -1, cv::Scalar(0, 230, 255), 1, cv::LINE_AA);
  }
  for (const auto& box : r.changed_regions) cv::rectangle(out, box, kChanged, 2, cv::LINE_AA);
  const double font = std::max(0.5, gt.cols / 1400.0);
  const int thick = std::max(1, static_cast<int>(font * 2));
  const int tile_side = r.tiles.empty() ? 128 : r.tiles.front().rect.width;
  const double scale = arrow_scale(r.tiles, 0.45 * tile_side);
  draw_tiles(out, r.tiles, scale, thick);
  draw_legend(out, r, scale, font, thick);
  const std::string line1 =
      fmt::format("dx {:+.3f}  dy {:+.3f} px  rot {:+.4f} deg  conf {:.2f}  blocks {} used  arrows x{:g}", r.dx, r.dy,
                  r.rotation_deg, r.confidence, r.tiles_used, scale);
  // One line per reason, so a long verdict is never cut at the frame edge.
  std::vector<std::string> lines;
  if (r.is_static) {
    lines.push_back("STATIC: pair accepted");
  } else {
    std::string rest = r.reason;
    std::string prefix = "NOT STATIC: ";
    for (size_t at; (at = rest.find("; ")) != std::string::npos; rest = rest.substr(at + 2)) {
      lines.push_back(prefix + rest.substr(0, at));
      prefix = "  ";
    }
    lines.push_back(prefix + rest);
  }
  const cv::Scalar colour = r.is_static ? cv::Scalar(80, 230, 80) : cv::Scalar(60, 60, 255);
  const int line_h = static_cast<int>(26 * font);
  cv::rectangle(out, cv::Rect(0, 0, out.cols, static_cast<int>(36 * font) + line_h * static_cast<int>(lines.size())),
                cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(out, line1, cv::Point(8, static_cast<int>(24 * font)), cv::FONT_HERSHEY_SIMPLEX, font,
              cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  for (size_t i = 0; i < lines.size(); ++i)
    cv::putText(out, lines[i], cv::Point(8, static_cast<int>(24 * font) + line_h * static_cast<int>(i + 1)),
                cv::FONT_HERSHEY_SIMPLEX, font * 0.9, colour, thick, cv::LINE_AA);
  return out;
}

}  // namespace flarerig
