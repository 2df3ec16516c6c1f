// Global search -> refinement on the reduced level -> pooled full-resolution fit, band chosen by its sigma.
#include "daemon/analysis/static_motion.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>

namespace flarerig {

CoarseMotion estimate_coarse_motion(const cv::Mat& gt_c, const cv::Mat& fl_c, const cv::Mat& gt_valid,
                                    const cv::Mat& fl_valid) {
  CoarseMotion out;
  out.search = masked_global_search(gt_c, fl_c, gt_valid, fl_valid, std::min(gt_c.cols, gt_c.rows) / 4);
  out.locked = out.search.found;
  if (!out.locked) return out;
  out.shift = out.search.shift;
  // Refine on the level itself: the search's answer is good to about one pixel of the level it came from.
  PooledAlignmentInput in;
  in.gt = gt_c;
  in.flare = fl_c;
  in.ignore = (gt_valid == 0) | (fl_valid == 0);
  in.gt_noise = estimate_sensor_noise(gt_c);
  in.flare_noise = estimate_sensor_noise(fl_c);
  in.band = {1.0, 3.0};
  in.block = 32;
  in.start = out.search.shift;
  in.with_rotation = false;  // few blocks on a level: a rotation there is noise; the full-resolution fit has it
  in.max_travel_px = 2.0 * (1 << out.search.level) + 2;
  out.level_fit = align_pooled(in);
  if (out.level_fit.valid) {
    out.shift = {out.level_fit.tx, out.level_fit.ty};
    out.theta = out.level_fit.theta;
  }
  return out;
}

PooledAlignment level_fit_at_full_resolution(const PooledAlignment& level, int factor) {
  PooledAlignment f = level;
  const double u = factor;
  f.tx *= u;
  f.ty *= u;
  f.sigma_tx *= u;
  f.sigma_ty *= u;
  f.sigma_translation *= u;
  f.crb_tx *= u;
  f.crb_ty *= u;
  f.crb_translation *= u;
  f.pixels_used *= factor * factor;
  for (auto& b : f.blocks) {
    b.rect = cv::Rect(b.rect.x * factor, b.rect.y * factor, b.rect.width * factor, b.rect.height * factor);
    b.shift *= u;
  }
  return f;
}

FineMotion estimate_fine_motion(const cv::Mat& gt, const cv::Mat& flare, const cv::Mat& ignore, int factor,
                                cv::Point2d start, double theta, bool locked, const StaticCheckOptions& o) {
  FineMotion out;
  out.gt_noise = o.sensor_noise.measured ? o.sensor_noise : estimate_sensor_noise(gt);
  out.flare_noise = o.sensor_noise.measured ? o.sensor_noise : estimate_sensor_noise(flare);
  PooledAlignmentInput in;
  in.gt = gt;
  in.flare = flare;
  in.ignore = ignore;
  in.ignore_factor = factor;
  in.gt_noise = out.gt_noise;
  in.flare_noise = out.flare_noise;
  in.block = o.block_size > 0 ? o.block_size : gt.total() > 4'000'000 ? 128 : gt.total() > 600'000 ? 64 : 32;
  in.start = start;
  in.start_theta = theta;
  // Without a lock the start is the tripod's prior (no motion): a fit that wanders off it found nothing.
  in.max_travel_px = locked ? 2.0 + factor : 3.0;
  // A start good to a few pixels (large reduction factors): first a wide band on part of the pixels.
  if (factor >= 4) {
    in.band = {2.0, 5.0};
    in.max_pixels = std::min<long long>(o.max_pixels > 0 ? o.max_pixels : 500'000, 500'000);
    const PooledAlignment c = align_pooled(in);
    if (c.valid) {
      in.start = {c.tx, c.ty};
      in.start_theta = c.theta;
    }
  }
  in.max_pixels = o.max_pixels;
  in.max_travel_px = std::max(2.0, in.max_travel_px - std::hypot(in.start.x - start.x, in.start.y - start.y));
  // The wider a band reaches into low frequencies, the more of a lens change's halo it reads as motion:
  // noiseless sim pairs (clean GT -> oil, dust, heavy; 18 pairs at 1024x683, bench/RESULTS.md "#26") put
  // the per-axis error at 0.006 px in the fine band, 0.019 px at 1/3 px and 0.032 px at 2/5 px, so a
  // band's floor is sigma_floor_px (measured for the fine band) times 1, 3 and 5.3.
  struct Candidate {
    AlignmentBand band;
    double floor_scale;
  };
  const Candidate bands[] = {{{o.smooth_sigma, o.highpass_sigma}, 1.0}, {{1.0, 3.0}, 3.0}, {{2.0, 5.0}, 5.3}};
  double best_total = std::numeric_limits<double>::infinity();
  for (const Candidate& c : bands) {
    if (out.bands_tried > 0 && !o.night_bands) break;
    in.band = c.band;
    const PooledAlignment f = align_pooled(in);
    ++out.bands_tried;
    out.noise_limited = out.noise_limited || f.noise_limited;
    const double floor = o.sigma_floor_px * c.floor_scale;
    const double total = f.valid ? std::hypot(f.sigma_translation, floor) : std::numeric_limits<double>::infinity();
    if (f.valid && total < best_total) {
      best_total = total;
      out.fit = f;
      out.band = c.band;
      out.floor_px = floor;
      in.start = {f.tx, f.ty};
      in.start_theta = f.theta;
    }
    // The fine band reads the PSF core, where a lens change moves the image least (docs/static-check.md,
    // "The lens-change floor"): keep it whenever its statistics are already below the floor.
    const double sigma_rot_deg = out.fit.sigma_theta * 180.0 / std::numbers::pi;
    if (out.fit.valid && out.fit.sigma_translation < 0.5 * o.sigma_floor_px &&
        !(sigma_rot_deg > 0.25 * o.max_rotation_deg))
      break;
    // A wider band cannot do better than its floor: stop when that alone is above what we have.
    const Candidate* next = &c + 1;
    if (next != std::end(bands) && o.sigma_floor_px * next->floor_scale >= best_total) break;
  }
  if (!out.fit.valid)
    out.floor_px = o.sigma_floor_px;
  else
    out.noise_limited = false;
  return out;
}

}  // namespace flarerig
