// The mask/ image `export --layout flare7k` writes beside input/ and gt/, in Flare7K's colour code (its
// evaluate.py extract_mask): light source RGB [0,0,255], glare [255,255,0], streak [255,0,0], the rest
// black. Light sources and glare are the pair masks `eval` uses (pair_metrics.h); streaks are defined here.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/light_sources.h"

namespace flarerig::flare7k {

// The streaks a scattering flare draws from its light sources. With A = the light the flare frame adds
// (luminance, both frames blurred with sigma 1 px, A = max(F - G, 0)) and, for each pixel, its nearest
// light source s and its distance r to it (1 px rings), a streak pixel is
//   1. added light: A > 0.1 G + 0.01, outside the light-source mask;
//   2. brighter than its ring: A > 1.5 M(s, r) + 0.01, M(s, r) the median of A over the ring r of s's
//      Voronoi cell (the halo, glare, is smooth in angle; a streak is a narrow peak in angle);
//   3. part of a radial line: its 8-connected component (>= 12 px) is elongated (major/minor axis of its
//      second moments >= 3) along the direction from s to the component's centroid (within 20 deg).
// Rule 3 leaves out ghosts (compact blobs) and the rings of dust diffraction (tangential).
struct StreakOptions {
  double blur_sigma_px = 1.0;
  double ring_factor = 1.5, floor = 0.01;
  int min_area_px = 12;
  double min_elongation = 3.0, max_angle_deg = 20.0;
};
cv::Mat streak_mask(const cv::Mat& gt_luminance, const cv::Mat& flare_luminance, const cv::Mat& sources_mask,
                    const std::vector<LightSource>& sources, const StreakOptions& options = {});

struct PairMaskSet {
  cv::Mat sources, glare, streak;  // CV_8U 0/255, disjoint: a light source wins over a streak, a streak over glare
  cv::Mat colour;                  // CV_8UC3, BGR (OpenCV order; the PNG file is RGB)
};
// From linear GT and flare frames (3-channel or luminance).
PairMaskSet pair_mask_set(const cv::Mat& gt_linear, const cv::Mat& flare_linear);

// Flare7K's colours in OpenCV's BGR order.
inline const cv::Vec3b kLightSourceBgr{255, 0, 0}, kGlareBgr{0, 255, 255}, kStreakBgr{0, 0, 255};

}  // namespace flarerig::flare7k
