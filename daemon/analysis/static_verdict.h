// The three-way verdict of the static check: the measured motion and its uncertainty against the limits.
#pragma once
#include "daemon/analysis/motion_fit.h"
#include "daemon/analysis/static_check.h"

namespace flarerig {

struct VerdictEvidence {
  MotionFit motion;
  bool rotation_fitted = false;       // enough tiles to fit a rotation
  double coarse_peak_ratio = 0;       // uniqueness of the coarse peak (repetitive texture aliases near 1)
  double median_tile_peak = 0;        // median block's share of signal in its gradient energy (low: too little light)
  double flare_clipped_fraction = 0;  // of the flare frame at the white level (high: overexposed by the flare)
  bool search_locked = true;          // the global search found a significant peak
  bool noise_limited = false;         // no measurement: in every band the structure was no stronger than the noise
  double crb_px = 0;                  // the frame's Cramer-Rao bound of the shift (0: not known)
  double corner_radius_px = 0;        // the frame's centre-to-corner distance (0: the rotation limit as given)
  double floor_px = -1;               // the model floor of the band measured (< 0: StaticCheckOptions::sigma_floor_px)
};

// Fills r.sigma_px, r.sigma_rotation_deg, r.motion_verdict, r.verdict, r.is_static, r.reason, r.advice
// from r's motion, scene-change and settings fields.
void decide_verdict(StaticCheckResult& r, const StaticCheckOptions& options, const VerdictEvidence& evidence,
                    const ExposureSettings* gt_settings, const ExposureSettings* flare_settings);

}  // namespace flarerig
