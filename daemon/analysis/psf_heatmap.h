// The PSF similarity heatmap a person reads: every position's score as a colour scaled to the data (not
// a fixed bar), the score written on each point in a colour that contrasts with its cell, axes in px
// (and plate mm when the plate -> pixel homography is known), a colour bar marking the minimum.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace flarerig {

struct HeatmapPoint {
  cv::Point2d at_px;            // source position in the frame
  std::optional<double> score;  // log-NCC to the reference; nullopt: not scored
  std::string label;            // written next to the point ("0.9991", "reference", "border")
  bool reference = false;
};

struct HeatmapScale {
  double low = 0.8, high = 1.0;  // the colour bar's ends
};

// Ends of the bar from the scores (reference excluded unless it is the only one), padded so that a
// field of near-identical scores still spans the colour map.
HeatmapScale heatmap_scale_for(const std::vector<HeatmapPoint>& points);

struct Heatmap {
  cv::Mat image;    // CV_8UC3
  cv::Rect plot;    // where the frame is drawn inside `image`
  double zoom = 1;  // image px per frame px inside `plot`
};

// The field radius within which the similarity stays above a threshold (psf_field_curve.h), drawn as a
// circle around the reference.
struct HeatmapRadius {
  cv::Point2d centre_px;
  double radius_px = 0;
  double threshold = 0.95;
  bool bound = false;  // the nearest point is already below: the radius is < radius_px (drawn dashed)
};

// plate_mm_to_px: 3x3 homography (CV_64F), or empty when positions are not plate millimetres.
Heatmap render_similarity_heatmap(const std::vector<HeatmapPoint>& points, cv::Size frame,
                                  const cv::Mat& plate_mm_to_px = {},
                                  const std::optional<HeatmapRadius>& radius = std::nullopt);

}  // namespace flarerig
