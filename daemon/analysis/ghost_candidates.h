// Ghost candidates: compact, smooth blobs (blurred discs a few to tens of px across) that stand out of
// their surround in a luminance image — the flare layer of a pair, or a whole frame — away from the light
// sources. Which of them are ghosts is the centrosymmetric model's call (ghost_model.h).
#pragma once
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/light_sources.h"

namespace flarerig {

struct GhostCandidate {
  double x_px = 0, y_px = 0;  // background-subtracted centroid, full-resolution pixels
  double radius_px = 0;       // radius of the disc the blob matches
  double energy = 0;          // summed luminance above the local background inside the disc
  double contrast = 0;        // mean luminance above the background inside the disc
  double snr = 0;             // detector response over its noise level
};

struct GhostCandidateOptions {
  double min_radius_px = 3;      // smallest ghost disc radius looked for (full resolution)
  double max_radius_px = 80;     // largest
  double min_snr = 8;            // detector response over its robust noise level
  int max_working_side = 2048;   // the search runs on a copy reduced to this long side (24 MP stays fast)
  int max_candidates = 500;      // the strongest ones are kept
  double source_clearance_px = 4;  // candidates this close to a light source's core (plus its size) are the source
};

// `luminance`: linear CV_32FC1. `sources`: the light sources of the same frame (excluded).
std::vector<GhostCandidate> find_ghost_candidates(const cv::Mat& luminance, const std::vector<LightSource>& sources,
                                                  const GhostCandidateOptions& options = {});

// Background-subtracted centroid of the blob near `at` of about `radius_px`, iterated (full resolution).
GhostCandidate refine_ghost_candidate(const cv::Mat& luminance, cv::Point2d at, double radius_px);

}  // namespace flarerig
