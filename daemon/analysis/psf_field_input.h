// From exposures to the field analysis' input — the one path `flarerig psf analyze` and calibration runs
// share: find the source, cut the bracket to the analysis window, turn a dark frame into a dark rate,
// fit the plate-mm -> image-px homography.
//
// The dark model (one, for both): decoded frames are black-level subtracted, so what a dark frame (source
// off) still holds grows with exposure time — stray light of the lab, dark current, a warm plate. It is
// turned into a rate (dark / its exposure time) and subtracted from every exposure's rate in the HDR
// merge. Subtracting a raw dark from every exposure instead over-subtracts the short ones by the ratio
// of the exposure times.
#pragma once
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "daemon/analysis/psf_field.h"
#include "drivers/core/error.h"

namespace flarerig {

// A dark frame (luminance) shot at `exposure_s` as a rate per second.
cv::Mat dark_rate(const cv::Mat& dark, double exposure_s);

// One field point from its bracket (any order; every frame the same size) and an optional dark rate.
// The source is found in the shortest exposure unless `expected_px` says where it is; nothing is
// returned when no source is seen there. The bracket and the dark are cut to the analysis window.
Result<std::optional<FieldPoint>> make_field_point(std::vector<BracketFrame> bracket, const cv::Mat& dark_per_s,
                                                   std::optional<cv::Point2d> expected_px, int max_radius);

struct PlateHomography {
  cv::Mat matrix;     // 3x3, empty when fewer than 4 points or the fit failed
  double rms_px = 0;  // reprojection error over the points
  size_t points = 0;
  nlohmann::json to_json() const;  // {"matrix": [9] or null, "rms_px", "points"}
};
PlateHomography fit_plate_homography(const std::vector<cv::Point2f>& plate_mm, const std::vector<cv::Point2f>& px);

}  // namespace flarerig
