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
  // How sharp its edge is: the ratio of the edge zone's high-pass energies through a 1 px and a 2 px
  // Gaussian (noise subtracted), which for a blurred step depends on the blur alone (0.5 for a perfect
  // step, towards 1/16 as it softens) -- not on the blob's shape, size or contrast; and the Gaussian
  // edge blur it means. A defocused ghost's edge is blurred by px; a lit window's only by the lens's core.
  double edge_sharpness = 0;        // the ratio (0 when no edge stands above the noise)
  double edge_sharpness_sigma = 0;  // its 1-sigma from the noise
  double edge_blur_px = 0;          // sigma of the edge (infinity when not measurable)
  bool sharp_edged = false;  // even at ratio - 2 sigma sharper than the options' limit: a scene blob, not a ghost
};

struct GhostCandidateOptions {
  double min_radius_px = 3;        // smallest ghost disc radius looked for (full resolution)
  double max_radius_px = 80;       // largest
  double min_snr = 8;              // detector response over its robust noise level
  int max_working_side = 2048;     // the search runs on a copy reduced to this long side (24 MP stays fast)
  int max_candidates = 2000;       // the strongest ones are kept
  double source_clearance_px = 4;  // candidates this close to a light source's core (plus its size) are the source
  double max_sharp_blur_px =
      1.3;  // an edge blurred less than this (by 2 sigma) is sharp: the scene, not a defocused ghost
};

// `luminance`: linear CV_32FC1. `sources`: the light sources of the same frame (excluded). `detect`, when
// given (same size, CV_32FC1), is what the blobs are searched on -- a pair's layer in units of its own
// noise, so that the shot noise of bright windows is not taken for blobs -- while the centroids, radii
// and energies are measured on `luminance`.
std::vector<GhostCandidate> find_ghost_candidates(const cv::Mat& luminance, const std::vector<LightSource>& sources,
                                                  const GhostCandidateOptions& options = {},
                                                  const cv::Mat& detect = cv::Mat());

// Background-subtracted centroid of the blob near `at` of about `radius_px`, iterated (full resolution).
GhostCandidate refine_ghost_candidate(const cv::Mat& luminance, cv::Point2d at, double radius_px);

// Fills the edge measures of a refined candidate (full resolution) and `sharp_edged`.
void measure_edge_sharpness(const cv::Mat& luminance, GhostCandidate& candidate, double max_sharp_blur_px);

}  // namespace flarerig
