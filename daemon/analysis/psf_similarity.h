// PSF similarity (DESIGN.md): does the scattering flare keep its shape across the field? A PSF spans
// 5-6 decades, so frames come as an exposure bracket and are HDR-merged; PSFs are compared in the log
// domain after sub-pixel alignment, and by their magnitude spectra (shift-invariant, no alignment error).
// Saturation, border truncation and empty patches are reported with a reason, never as NaN.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/core/error.h"

namespace flarerig {

struct BracketFrame {
  cv::Mat linear;  // CV_32FC1 luminance, 1.0 = white level
  double exposure_s = 0;
};

struct HdrOptions {
  double saturation = 0.95;  // samples at or above are clipped: unusable
  double floor = 2e-4;       // samples at or below are noise / quantisation: unusable
};

struct HdrResult {
  cv::Mat radiance;    // CV_64FC1, frame value per second
  cv::Mat unresolved;  // CV_8U: no usable sample (clipped in every exposure)
};

// Exposure-weighted (triangle weight on the value, times the exposure) mean of value / exposure over the
// usable samples; `dark_per_s` (optional, same units) is subtracted.
Result<HdrResult> merge_hdr(const std::vector<BracketFrame>& bracket, const cv::Mat& dark_per_s = {},
                            const HdrOptions& options = {});

struct PsfPatch {
  bool ok = false;
  std::string reason;                   // why not ok, or a warning ("truncated at the border")
  bool truncated = false;               // the crop reached the frame border
  bool clipped = false;                 // unresolved (clipped) pixels inside the crop
  bool overlapping = false;             // another source (a compact peak >= 5 % of this one) inside the crop
  cv::Point2d other_source;             // where, frame pixels (when overlapping)
  cv::Point2d centroid;                 // frame pixels
  int radius = 0;                       // crop half-size, px
  double ee50 = 0, ee80 = 0, ee95 = 0;  // encircled-energy radii, px
  // Streak orientation of the tails (beyond EE50): the structure tensor of the log PSF. A streak (a
  // scratch, a wiped smear) has gradients across it, so the tensor is anisotropic; a round PSF is not.
  double streak_deg = 0;        // direction of the streak, degrees in [0, 180), x to the right, y down
  double streak_coherence = 0;  // 0 (no preferred direction) .. 1 (one straight streak)
  cv::Mat psf;                  // CV_64FC1, (2 radius + 1)^2, unit energy, centroid at the centre pixel
};

// Cuts the PSF around `approx` (the expected source position): peak search within `search_px`, centroid,
// crop radius from encircled energy (the radius holding `energy_fraction` of the energy within max_radius).
PsfPatch extract_psf(const HdrResult& hdr, cv::Point2d approx, int max_radius, int search_px = 12,
                     double energy_fraction = 0.995);

struct PsfSimilarity {
  bool comparable = false;
  std::string reason;
  double log_ncc = 0;                // NCC of log10(psf + 1e-7) after sub-pixel alignment, on the common crop
  double spectrum = 0;               // NCC of the magnitude spectra
  double ee80_ratio = 0;             // b.ee80 / a.ee80
  bool streak_defined = false;       // both PSFs have a streak (coherence >= kStreakCoherence)
  double streak_angle_diff_deg = 0;  // 0 .. 90, only when streak_defined
};

inline constexpr double kStreakCoherence = 0.15;  // below: no streak worth an orientation

PsfSimilarity compare_psfs(const PsfPatch& a, const PsfPatch& b);

}  // namespace flarerig
