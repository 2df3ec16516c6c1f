// The static check's motion estimate in two steps: a global search with a significance test on the
// reduced level (then refined there), and the pooled full-resolution fit in the band that measures best.
#pragma once
#include <opencv2/core.hpp>

#include "daemon/analysis/masked_search.h"
#include "daemon/analysis/noise_model.h"
#include "daemon/analysis/pooled_alignment.h"
#include "daemon/analysis/static_check.h"

namespace flarerig {

struct CoarseMotion {
  MaskedSearchResult search;  // shift in reduced-level pixels
  bool locked = false;        // the search found a significant peak (else: the tripod's prior, zero)
  cv::Point2d shift{0, 0};    // reduced-level pixels, refined on the level when locked
  double theta = 0;
  PooledAlignment level_fit;  // the refinement on the level (translation only), in level pixels
};

// The level's fit as a measurement in full-resolution pixels (for when no full-resolution band can
// measure): its binning is a wide band of its own, so it gets the widest band's floor.
PooledAlignment level_fit_at_full_resolution(const PooledAlignment& level, int factor);

// gt_c, fl_c: reduced-level luminance; valid masks per frame (CV_8U, non-zero = usable).
CoarseMotion estimate_coarse_motion(const cv::Mat& gt_c, const cv::Mat& fl_c, const cv::Mat& gt_valid,
                                    const cv::Mat& fl_valid);

struct FineMotion {
  PooledAlignment fit;
  AlignmentBand band;
  double floor_px = 0;  // the band's model floor (the lens change's displacement in that band), px
  SensorNoise gt_noise, flare_noise;
  int bands_tried = 0;
  bool noise_limited = false;  // no valid fit, and the bands failed for want of signal above the noise
};

// The pooled fit at full resolution from `start` (full-resolution px), ignore mask at 1 / factor.
// Reads the fine band of `options` first; when the statistics, not the lens-change floor, limit that
// measurement (sigma above half the floor), also wider night bands, and keeps the band whose total error,
// statistics and the band's own lens-change floor in quadrature, is smallest.
FineMotion estimate_fine_motion(const cv::Mat& gt, const cv::Mat& flare, const cv::Mat& ignore, int factor,
                                cv::Point2d start, double theta, bool locked, const StaticCheckOptions& options);

}  // namespace flarerig
