// Static check: did the camera move, did the scene change, did the exposure settings change, between a
// GT frame and a flare frame? Works on structure (gradients), never on intensity, so flare is not motion.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/analysis/light_sources.h"
#include "drivers/core/error.h"
#include "drivers/core/frame.h"

namespace flarerig {

struct StaticCheckOptions {
  double max_shift_px = 0.25;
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
  // Quality knobs (the bench varies them): DFT upsampling factor, tiles, coarse level size.
  int upsample = 100;
  int max_tiles = 16;
  int tile_size = 0;          // 0: 128 px up to 1024 px frames, 192 px above
  int coarse_max_side = 512;  // the reduced level's longer side at most (1024 before #13 part 2: 4x the work, same error)
  // The tiles' band-pass (full resolution): pre-smoothing before the gradients, minus a blur of
  // highpass_sigma so glare halos do not count. No pre-smoothing and 1.5 px since #13 part 2 (1.0 and
  // 4.0 before): an oil film's PSF is asymmetric, its halo moves "the image" by 0.03-0.05 px at
  // 0.05-0.15 cycles/px and not at all in its core's band (0.15-0.25), which the fine band reads;
  // 24 MP clean GT -> oil error 0.039 -> 0.013 px (docs/static-check.md, "The lens-change floor").
  // The reduced level (coarse shift, masks, scene change) keeps 1.0 and 4.0.
  double smooth_sigma = 0.0;
  double highpass_sigma = 1.5;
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

struct TileMeasurement {
  cv::Rect rect;          // GT pixel coordinates
  cv::Point2d shift;      // flare relative to GT, px (zero when NoPeak)
  double peak = 0;        // correlation peak height
  TileVerdict verdict = TileVerdict::Used;
};

struct StaticCheckResult {
  double dx = 0, dy = 0, rotation_deg = 0;
  double confidence = 0;
  bool scene_change = false;
  bool settings_match = true;
  StaticVerdict verdict = StaticVerdict::Undetermined;
  StaticVerdict motion_verdict = StaticVerdict::Undetermined;  // camera motion alone (no scene / settings)
  bool is_static = false;         // verdict == Static
  double sigma_px = 0;            // standard error of the translation (larger axis), px
  double sigma_rotation_deg = 0;  // standard error of the rotation
  std::string reason;             // why it is moved or undetermined ("" when static)
  std::string advice;             // what to do when undetermined ("" otherwise)
  int tiles_used = 0;             // tiles with verdict Used
  std::vector<TileMeasurement> tiles;  // every tile tried, with its own shift and verdict
  double residual_px = 0;         // RMS of tile shifts about the fitted motion
  double changed_fraction = 0;    // of the compared (non-flare) area
  std::vector<cv::Rect> changed_regions;  // GT pixel coordinates
  std::vector<LightSource> gt_sources;
  cv::Mat flare_mask;             // CV_8U, GT coordinates: where flare is expected and ignored
  double elapsed_ms = 0;
};

// Both images linear (CV_32FC1 or CV_32FC3), 1.0 = white level, same size.
// Errors: BadInput for a size mismatch, an empty image, or a frame with no structure to align (all dark).
Result<StaticCheckResult> check_static(const cv::Mat& gt, const cv::Mat& flare, const StaticCheckOptions& options = {},
                                       const ExposureSettings* gt_settings = nullptr,
                                       const ExposureSettings* flare_settings = nullptr);

std::string describe_settings_difference(const ExposureSettings& a, const ExposureSettings& b);

}  // namespace flarerig
