// Static check: did the camera move, did the scene change, did the exposure settings change, between a
// GT frame and a flare frame? Works on structure (gradients), never on intensity, so flare is not motion.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/light_sources.h"
#include "daemon/analysis/noise_model.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct StaticCheckOptions {
  double max_shift_px = 0.25;
  // The rotation limit is this or the rotation that moves a corner by max_shift_px, whichever is larger
  // (static_verdict.cpp): a rotation that keeps every pixel within the shift limit is static.
  double max_rotation_deg = 0.01;
  // The verdict compares the measured motion with the limits at k_sigma standard errors: static when
  // |shift| + k sigma < max_shift_px (and the same for rotation), moved when |shift| - k sigma >
  // max_shift_px, undetermined otherwise. k = 2: measured false-accept / false-reject rates in
  // bench/RESULTS.md ("Hard cases"). sigma_floor_px is added in quadrature to the statistical error: the
  // part of the error no tile scatter shows (a lens change between the frames moves the image "position"
  // by 0.01-0.03 px, docs/static-check.md). 0.015 px: the floor sweep of the hard-case bench puts 94 % of
  // the axis errors inside 2 sigma (0.01 px: 87 %).
  double k_sigma = 2.0;
  double sigma_floor_px = 0.015;
  double min_confidence = 0.3;  // no longer part of the verdict (kept so old plans still read); see k_sigma
  // Quality knobs (the bench varies them). The motion is fitted over every usable pixel (docs/static-check.md,
  // "The estimator"): max_pixels caps the pixels the full-resolution fit reads (an even subset of its blocks
  // above it; 0 = all; the statistical sigma grows as 1 / sqrt(pixels)), block_size is the fit's block (0: 64 px up to 4 MP, 128 px above), the unit of its
  // robustness check and of its covariance.
  long long max_pixels =
      2'000'000;  // 2 MP: at 24 MP the statistics are then ~3x a full frame's, still far below the floor
  int block_size = 0;
  // The fine band the fit reads first: pre-smoothing before the gradients, minus a blur of highpass_sigma so
  // glare halos do not count. No pre-smoothing and 1.5 px (#13 part 2): an oil film's PSF is asymmetric, its
  // halo moves "the image" by 0.03-0.05 px at 0.05-0.15 cycles/px and not at all in its core's band
  // (0.15-0.25), which this band reads. When the statistics, not that floor, limit the measurement (night
  // frames), wider bands (1/3 px, 2/5 px) are fitted too and the smallest sigma is kept.
  double smooth_sigma = 0.0;
  double highpass_sigma = 1.5;
  bool night_bands = true;  // false: the fine band only (the bench measures each band so)
  // The global search's peak must stand this many robust standard deviations above its correlation
  // surface to count; below it the frame holds too little structure to search and the fit starts from zero.
  double min_significance = 7.0;
  // The sensor's noise when known (a sensor-calibration session, or the camera's ISO); unset (measured =
  // false): each frame's own noise is measured from its pixels.
  SensorNoise sensor_noise;
  // Kept so old plans and scripts still read; the pooled fit has no DFT grid or tile count.
  int upsample = 100;
  int max_tiles = 16;
  int tile_size = 0;
  int coarse_max_side = 512;  // the reduced level's longer side at most (masks, sources, search, scene change)
  bool detect_scene_change = true;
};

enum class TileVerdict {
  Used,     // its shift carries the motion fit
  Outlier,  // measured, but disagrees with the fit (or too weak a peak to count): zero weight
  NoPeak,   // no usable correlation peak: not measured
};

enum class StaticVerdict {
  Static,        // the whole uncertainty interval is inside the limits, nothing changed
  Moved,         // the camera moved beyond a limit for sure, or the scene / exposure settings changed
  Undetermined,  // the interval straddles a limit: the measurement cannot tell (see `advice`)
};

const char* to_string(StaticVerdict verdict);  // "static", "moved", "undetermined"

struct TileMeasurement {  // one block of the pooled fit
  cv::Rect rect;          // GT pixel coordinates
  cv::Point2d shift;      // flare relative to GT, px (zero when NoPeak)
  double peak = 0;        // share of the block's gradient energy that is signal (0..1)
  TileVerdict verdict = TileVerdict::Used;
};

struct StaticCheckResult {
  double dx = 0, dy = 0, rotation_deg = 0;
  double confidence = 0;
  bool scene_change = false;
  bool settings_match = true;
  StaticVerdict verdict = StaticVerdict::Undetermined;
  StaticVerdict motion_verdict = StaticVerdict::Undetermined;  // camera motion alone (no scene / settings)
  bool is_static = false;                                      // verdict == Static
  double sigma_px = 0;                                         // standard error of the translation (larger axis), px
  double sigma_rotation_deg = 0;                               // standard error of the rotation
  // The Cramer-Rao bound of the shift (larger axis) and of the rotation over the pixels the fit used, from
  // the same noise weights (DESIGN.md: 1 / sqrt(sum (dI/dx)^2 / (var_GT + var_flare))); +inf: no information.
  double crb_px = 0;
  double crb_rotation_deg = 0;
  double search_significance = 0;  // of the global search's peak (>= min_significance: it locked)
  bool search_locked = false;
  SensorNoise gt_noise, flare_noise;  // the noise models the fit weighted by
  double signal_fraction = 0;         // median block: share of the band's gradient energy that is signal
  long long pixels_used = 0;
  double band_smooth_sigma = 0, band_highpass_sigma = 0;  // the band of the answer
  std::string reason;                                     // why it is moved or undetermined ("" when static)
  std::string advice;                                     // what to do when undetermined ("" otherwise)
  int tiles_used = 0;                                     // blocks with verdict Used
  std::vector<TileMeasurement> tiles;                     // every block fitted, with its own shift and verdict
  double residual_px = 0;                                 // RMS of the used blocks' own shifts about the fitted motion
  double changed_fraction = 0;                            // of the compared (non-flare) area
  std::vector<cv::Rect> changed_regions;                  // GT pixel coordinates
  std::vector<LightSource> gt_sources;
  cv::Mat flare_mask;  // CV_8U, GT coordinates: where flare is expected and ignored
  double elapsed_ms = 0;
};

// Both images linear (CV_32FC1 or CV_32FC3), 1.0 = white level, same size.
// Errors: BadInput for a size mismatch, an empty image, or a frame with no structure to align (all dark).
Result<StaticCheckResult> check_static(const cv::Mat& gt, const cv::Mat& flare, const StaticCheckOptions& options = {},
                                       const ExposureSettings* gt_settings = nullptr,
                                       const ExposureSettings* flare_settings = nullptr);

std::string describe_settings_difference(const ExposureSettings& a, const ExposureSettings& b);

}  // namespace flarerig
