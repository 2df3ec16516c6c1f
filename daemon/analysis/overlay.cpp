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

cv::Mat render_static_overlay(const cv::Mat& gt_img, const cv::Mat& flare_img, const StaticCheckResult& r) {
  cv::Mat gt = to_luminance(gt_img), fl = to_luminance(flare_img);
  const cv::Point2d c((gt.cols - 1) / 2.0, (gt.rows - 1) / 2.0);
  const double th = r.rotation_deg * std::numbers::pi / 180.0, ca = std::cos(th), sa = std::sin(th);
  cv::Mat m = (cv::Mat_<double>(2, 3) << ca, -sa, c.x - ca * c.x + sa * c.y + r.dx, sa, ca, c.y - sa * c.x - ca * c.y + r.dy);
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
      o[x] = cv::Vec3b(cv::saturate_cast<uchar>(b[x] * (1 - a) + tint[0] * a), cv::saturate_cast<uchar>(b[x] * (1 - a) + tint[1] * a),
                       cv::saturate_cast<uchar>(b[x] * (1 - a) + tint[2] * a));
    }
  }
  if (!r.flare_mask.empty()) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(r.flare_mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(out, contours, -1, cv::Scalar(0, 230, 255), 1, cv::LINE_AA);
  }
  for (const auto& box : r.changed_regions) cv::rectangle(out, box, cv::Scalar(40, 40, 255), 2, cv::LINE_AA);
  const double font = std::max(0.5, gt.cols / 1400.0);
  const int thick = std::max(1, static_cast<int>(font * 2));
  const std::string line1 = fmt::format("dx {:+.3f}  dy {:+.3f} px  rot {:+.4f} deg  conf {:.2f}", r.dx, r.dy, r.rotation_deg, r.confidence);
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
  cv::rectangle(out, cv::Rect(0, 0, out.cols, static_cast<int>(36 * font) + line_h * static_cast<int>(lines.size())), cv::Scalar(0, 0, 0),
                cv::FILLED);
  cv::putText(out, line1, cv::Point(8, static_cast<int>(24 * font)), cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  for (size_t i = 0; i < lines.size(); ++i)
    cv::putText(out, lines[i], cv::Point(8, static_cast<int>(24 * font) + line_h * static_cast<int>(i + 1)), cv::FONT_HERSHEY_SIMPLEX,
                font * 0.9, colour, thick, cv::LINE_AA);
  return out;
}

}  // namespace flarerig
