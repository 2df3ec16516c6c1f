#include "daemon/analysis/psf_field_input.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>

#include "daemon/analysis/light_sources.h"

namespace flarerig {

cv::Mat dark_rate(const cv::Mat& dark, double exposure_s) { return dark / exposure_s; }

Result<std::optional<FieldPoint>> make_field_point(std::vector<BracketFrame> bracket, const cv::Mat& dark_per_s,
                                                   std::optional<cv::Point2d> expected_px, int max_radius) {
  if (bracket.empty()) return fail(ErrorCode::BadInput, "a field point needs at least one exposure");
  const cv::Size frame = bracket.front().linear.size();
  for (const auto& b : bracket)
    if (b.linear.size() != frame)
      return fail(ErrorCode::BadInput, "every exposure of a field point must have the same size");
  if (!dark_per_s.empty() && dark_per_s.size() != frame)
    return fail(ErrorCode::BadInput, "the dark frame must have the size of the exposures");
  std::sort(bracket.begin(), bracket.end(), [](const auto& a, const auto& b) { return a.exposure_s < b.exposure_s; });
  FieldPoint pt;
  if (expected_px) {
    pt.expected = *expected_px;
  } else {
    const auto found = detect_light_sources(bracket.front().linear);
    if (found.empty()) return std::optional<FieldPoint>{};
    pt.expected = {found[0].x_px, found[0].y_px};
  }
  const cv::Rect win = field_window(pt.expected, frame, max_radius);
  if (win.empty()) return fail(ErrorCode::BadInput, "the source position is outside the frame");
  pt.offset = win.tl();
  for (auto& b : bracket) pt.bracket.push_back({b.linear(win).clone(), b.exposure_s});
  if (!dark_per_s.empty()) pt.dark_per_s = dark_per_s(win).clone();
  return std::optional<FieldPoint>{std::move(pt)};
}

nlohmann::json PlateHomography::to_json() const {
  nlohmann::json m = nullptr;
  if (!matrix.empty()) {
    m = nlohmann::json::array();
    for (int k = 0; k < 9; ++k) m.push_back(matrix.at<double>(k / 3, k % 3));
  }
  return {{"matrix", m}, {"rms_px", rms_px}, {"points", points}};
}

PlateHomography fit_plate_homography(const std::vector<cv::Point2f>& plate_mm, const std::vector<cv::Point2f>& px) {
  PlateHomography h;
  h.points = plate_mm.size();
  if (plate_mm.size() < 4 || plate_mm.size() != px.size()) return h;
  h.matrix = cv::findHomography(plate_mm, px);
  if (h.matrix.empty()) return h;
  std::vector<cv::Point2f> proj;
  cv::perspectiveTransform(plate_mm, proj, h.matrix);
  double ss = 0;
  for (size_t k = 0; k < proj.size(); ++k) ss += std::pow(cv::norm(proj[k] - px[k]), 2);
  h.rms_px = std::sqrt(ss / static_cast<double>(proj.size()));
  return h;
}

}  // namespace flarerig
