// A field of PSFs (one per source position, each an HDR bracket) against the reference nearest the frame
// centre: the per-point metrics, a summary, and two pictures — a heatmap of similarity over the field and
// a contact sheet of the log-scaled PSFs.
#pragma once
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/analysis/psf_field_curve.h"
#include "daemon/analysis/psf_similarity.h"

namespace flarerig {

struct FieldPoint {
  cv::Point2d expected;  // where the source should be, frame px
  std::vector<BracketFrame> bracket;
  cv::Mat dark_per_s;  // optional
  // The bracket (and dark) may be a cut-out of the frame to save memory: `offset` is its top-left in the
  // frame. It must cover field_window(expected, frame, max_radius).
  cv::Point offset{0, 0};
};

// The part of the frame the analysis reads around a source position.
cv::Rect field_window(cv::Point2d expected, cv::Size frame, int max_radius);

struct FieldResult {
  nlohmann::json report;           // similarity.json; report["summary"]["field_similarity"] is the curve fit
  cv::Mat heatmap, contact_sheet;  // CV_8UC3
  cv::Mat field_curve;             // CV_8UC3: similarity against distance from the reference
  FieldFit fit;
};

// plate_mm_to_px (3x3, optional): the heatmap's axes also read in plate millimetres. `fit`: the
// threshold and the optics for similarity against field distance (psf_field_curve.h).
Result<FieldResult> analyze_psf_field(const std::vector<FieldPoint>& points, cv::Size frame, int max_radius,
                                      const cv::Mat& plate_mm_to_px = {}, const FieldFitOptions& fit = {});

}  // namespace flarerig
