// Pipeline: masks -> coarse global shift on a reduced level -> sub-pixel shifts on textured tiles at full
// resolution -> robust fit of translation + rotation -> scene-change cells -> confidence -> verdict (sigma).
#include "daemon/analysis/static_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <numbers>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/motion_fit.h"
#include "daemon/analysis/reduced_level.h"
#include "daemon/analysis/scene_change.h"
#include "daemon/analysis/static_check_input.h"
#include "daemon/analysis/static_verdict.h"
#include "daemon/analysis/subpixel_shift.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

// The reduced level's band-pass (coarse shift, scene change): smooth, so that noise and aliasing of the
// reduction do not count; the tiles have their own (StaticCheckOptions::smooth_sigma, highpass_sigma).
constexpr double kCoarseSmooth = 1.0, kCoarseHighpass = 4.0;
// A median tile correlation below this: the frames are noise-limited in the tiles' band.
constexpr double kNoiseLimitedPeak = 0.3;

// Where the flare frame (moved back by the coarse shift) is clearly brighter than the GT, in regions
// connected to a GT light source: glare, streaks, ghosts made brighter by the degradation.
cv::Mat added_light_region(const cv::Mat& gt, const cv::Mat& fl, double dx, double dy, const std::vector<LightSource>& sources,
                           int factor) {
  cv::Mat back;
  cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, -dx, 0, 1, -dy);
  cv::warpAffine(fl, back, m, fl.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  cv::Mat g, f;
  cv::GaussianBlur(gt, g, cv::Size(), 3, 3, cv::BORDER_REFLECT);
  cv::GaussianBlur(back, f, cv::Size(), 3, 3, cv::BORDER_REFLECT);
  cv::Mat d = f - g;
  // Uniform haze (veiling glare) is a global offset, not flare near a source: measure from its median.
  std::vector<float> sample;
  for (size_t i = 0; i < d.total(); i += std::max<size_t>(1, d.total() / 100000)) sample.push_back(d.ptr<float>()[i]);
  std::nth_element(sample.begin(), sample.begin() + static_cast<long>(sample.size() / 2), sample.end());
  d -= sample[sample.size() / 2];
  cv::Scalar mean, sd;
  cv::meanStdDev(d, mean, sd);
  cv::Mat added = (d > 0.2 * g + 1.5 * sd[0]) & (d > 0);
  // Seeds: discs around the sources; keep the added-light components that touch them, but never further
  // from a source than its glare can reach (uniform veiling glare must not mask the whole frame).
  cv::Mat seeds(gt.size(), CV_8U, cv::Scalar(0)), reach(gt.size(), CV_8U, cv::Scalar(0));
  for (const auto& s : sources) {
    const cv::Point at(static_cast<int>(s.x_px / factor), static_cast<int>(s.y_px / factor));
    cv::circle(seeds, at, static_cast<int>(4 + std::sqrt(s.area_px) / factor), cv::Scalar(255), cv::FILLED);
    cv::circle(reach, at, static_cast<int>((24 + 6 * std::sqrt(s.area_px)) / factor), cv::Scalar(255), cv::FILLED);
  }
  added &= reach;
  added |= seeds;
  cv::Mat labels;
  const int n = cv::connectedComponents(added, labels, 8, CV_32S);
  std::vector<uchar> keep(static_cast<size_t>(n), 0);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* sd8 = seeds.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x) if (sd8[x] && l[x] > 0) keep[static_cast<size_t>(l[x])] = 255;
  }
  cv::Mat out(gt.size(), CV_8U);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x) o[x] = keep[static_cast<size_t>(l[x])];
  }
  cv::dilate(out, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9)));
  return out;
}

// Full-resolution window of a reduced-level mask (nearest block), without building the full mask.
cv::Mat mask_window(const cv::Mat& mask_c, int factor, cv::Rect window) {
  cv::Mat out(window.size(), CV_8U);
  for (int y = 0; y < window.height; ++y) {
    const uchar* in = mask_c.ptr<uchar>(std::min((window.y + y) / factor, mask_c.rows - 1));
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < window.width; ++x) o[x] = in[std::min((window.x + x) / factor, mask_c.cols - 1)];
  }
  return out;
}

// Gradient noise at full resolution from a few horizontal strips (the median over strips), so that a
// 24 MP frame is not smoothed and differentiated whole just to learn its noise level.
double strip_noise(const cv::Mat& image, double sigma) {
  // Eight 64 x 512 px strips from top to bottom, their columns spread over the width: enough pixels for a
  // median absolute gradient on any frame size (0.26 MP whatever the sensor).
  const int strips = 8, height = std::min(64, image.rows), width = std::min(512, image.cols);
  std::vector<double> noise;
  for (int i = 0; i < strips; ++i) {
    const int y = (image.rows - height) * i / (strips - 1), x = (image.cols - width) * ((3 * i) % strips) / (strips - 1);
    noise.push_back(gradient_noise(luminance_window(image, cv::Rect(x, y, width, height)), sigma));
  }
  std::nth_element(noise.begin(), noise.begin() + strips / 2, noise.end());
  return noise[strips / 2];
}

// Every length of the result from the pixels of the frames given to full-resolution pixels (reduce > 1:
// the frames were decoded at 1/reduce), before the verdict compares them with the limits.
void to_full_resolution(StaticCheckResult& r, MotionFit& motion, std::vector<LightSource> sources, int reduce) {
  const double u = reduce;
  for (auto& s : sources) {
    s.x_px = (s.x_px + 0.5) * u - 0.5;
    s.y_px = (s.y_px + 0.5) * u - 0.5;
    s.area_px *= u * u;
    s.bounds = cv::Rect(s.bounds.x * reduce, s.bounds.y * reduce, s.bounds.width * reduce, s.bounds.height * reduce);
  }
  r.gt_sources = std::move(sources);
  if (reduce == 1) return;
  r.dx *= u;
  r.dy *= u;
  r.residual_px *= u;
  motion.tx *= u;
  motion.ty *= u;
  motion.residual *= u;
  motion.sigma_tx *= u;
  motion.sigma_ty *= u;
  motion.sigma_translation *= u;
  for (auto& t : r.tiles) {
    t.rect = cv::Rect(t.rect.x * reduce, t.rect.y * reduce, t.rect.width * reduce, t.rect.height * reduce);
    t.shift *= u;
  }
  for (auto& b : r.changed_regions) b = cv::Rect(b.x * reduce, b.y * reduce, b.width * reduce, b.height * reduce);
  if (!r.flare_mask.empty())
    cv::resize(r.flare_mask, r.flare_mask, cv::Size(r.flare_mask.cols * reduce, r.flare_mask.rows * reduce), 0, 0, cv::INTER_NEAREST);
}

}  // namespace

std::string describe_settings_difference(const ExposureSettings& a, const ExposureSettings& b) {
  std::string out;
  auto add = [&](const std::string& s) { out += (out.empty() ? "" : ", ") + s; };
  if (a.iso != b.iso) add(fmt::format("ISO {} -> {}", a.iso, b.iso));
  if (std::abs(a.shutter_s - b.shutter_s) > 1e-9 * std::max(a.shutter_s, b.shutter_s)) add(fmt::format("shutter {:g}s -> {:g}s", a.shutter_s, b.shutter_s));
  if (std::abs(a.aperture_f - b.aperture_f) > 1e-6) add(fmt::format("aperture f/{:g} -> f/{:g}", a.aperture_f, b.aperture_f));
  if (std::abs(a.focal_length_mm - b.focal_length_mm) > 1e-6) add(fmt::format("focal length {:g}mm -> {:g}mm", a.focal_length_mm, b.focal_length_mm));
  if (a.white_balance != b.white_balance) add("white balance " + a.white_balance + " -> " + b.white_balance);
  return out;
}

Result<StaticCheckResult> check_static(const cv::Mat& gt_img, const cv::Mat& flare_img, const StaticCheckOptions& o,
                                       const ExposureSettings* gt_settings, const ExposureSettings* flare_settings) {
  return check_static_at_reduction(gt_img, flare_img, 1, o, gt_settings, flare_settings);
}

Result<StaticCheckResult> check_static_at_reduction(const cv::Mat& gt_img, const cv::Mat& flare_img, int reduce, const StaticCheckOptions& o,
                                                    const ExposureSettings* gt_settings, const ExposureSettings* flare_settings) {
  const auto t0 = std::chrono::steady_clock::now();
  if (reduce < 1) return fail(ErrorCode::BadInput, fmt::format("decode reduction must be >= 1, got {}", reduce));
  if (gt_img.empty() || flare_img.empty()) return fail(ErrorCode::BadInput, "empty image");
  if (gt_img.size() != flare_img.size())
    return fail(ErrorCode::BadInput, fmt::format("size mismatch: GT is {}x{}, flare is {}x{}", gt_img.cols, gt_img.rows,
                                                 flare_img.cols, flare_img.rows));
  if (std::min(gt_img.cols, gt_img.rows) < 64) return fail(ErrorCode::BadInput, "images smaller than 64 px cannot be checked");
  StaticCheckResult r;
  // Everything but the tiles runs on a reduced level (<= coarse_max_side): masks, sources, coarse shift,
  // tile choice, scene change. Full resolution is read only inside the chosen tiles (and a few noise strips).
  int factor = 1;
  while (std::max(gt_img.cols, gt_img.rows) / factor > o.coarse_max_side) factor *= 2;
  const ReducedLevel gt_level = reduce_level(gt_img, factor), fl_level = reduce_level(flare_img, factor);
  const cv::Mat &gt_c = gt_level.mean, &fl_c = fl_level.mean;
  double gt_max = 0, fl_max = 0;
  cv::minMaxLoc(gt_level.max, nullptr, &gt_max);
  cv::minMaxLoc(fl_level.max, nullptr, &fl_max);
  if (!(gt_max > 1e-5)) return fail(ErrorCode::BadInput, "the GT frame is all dark: nothing to align");
  if (!(fl_max > 1e-5)) return fail(ErrorCode::BadInput, "the flare frame is all dark: nothing to align");

  const double scale = std::max(1.0, std::min(gt_img.cols, gt_img.rows) / 700.0);
  // Light sources are a property of the scene: found in the GT (reported in full-resolution pixels, the
  // peak and clipping from the block maxima). Clipping is a property of each frame.
  const std::vector<LightSource> sources_c = detect_light_sources(gt_c);
  std::vector<LightSource> gt_sources;  // in the pixels of the frames given (reported in full-resolution pixels)
  for (LightSource s : sources_c) {
    const cv::Rect b = s.bounds & cv::Rect(0, 0, gt_c.cols, gt_c.rows);
    if (b.area() > 0) cv::minMaxLoc(gt_level.max(b), nullptr, &s.peak);
    s.saturated = s.saturated || s.peak >= 0.98;
    s.x_px = (s.x_px + 0.5) * factor - 0.5;
    s.y_px = (s.y_px + 0.5) * factor - 0.5;
    s.area_px *= factor * factor;
    s.bounds = cv::Rect(s.bounds.x * factor, s.bounds.y * factor, s.bounds.width * factor, s.bounds.height * factor);
    gt_sources.push_back(s);
  }
  const int sat_margin_c = (static_cast<int>(std::lround(4 * scale)) + 2 + factor - 1) / factor;
  const cv::Mat gt_sat_c = saturation_mask(gt_level.max, 0.98, sat_margin_c), fl_sat_c = saturation_mask(fl_level.max, 0.98, sat_margin_c);
  const cv::Mat gt_region_c = flare_region_mask(gt_c.size(), sources_c, 10 * scale / factor, 3.0);

  // Very noisy night frames: smooth more before taking gradients.
  // 1. Coarse global shift on the reduced level (the whole shift range, any size up to ~1/4 frame). Both
  //    frames get the same mask, so the mask itself carries no shift.
  const cv::Mat coarse_mask = gt_sat_c | fl_sat_c | gt_region_c;
  const double sigma_c = kCoarseSmooth;
  // A frame clipped (nearly) everywhere has nothing left to align: no measurement, and the advice says why.
  const double flare_clipped = cv::countNonZero(fl_level.mean >= 0.98) / static_cast<double>(fl_c.total());
  if (flare_clipped > 0.5 && cv::countNonZero(coarse_mask) >= 0.99 * static_cast<double>(coarse_mask.total())) {
    r.flare_mask = cv::Mat(gt_img.size(), CV_8U, cv::Scalar(255));
    VerdictEvidence none;
    none.motion.sigma_tx = none.motion.sigma_ty = none.motion.sigma_theta = none.motion.sigma_translation = std::numeric_limits<double>::infinity();
    none.flare_clipped_fraction = flare_clipped;
    to_full_resolution(r, none.motion, gt_sources, reduce);
    decide_verdict(r, o, none, gt_settings, flare_settings);
    r.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
  const cv::Mat sa_c = structure_image(gt_c, coarse_mask, sigma_c, gradient_noise(gt_c, sigma_c), kCoarseHighpass);
  const cv::Mat sb_c = structure_image(fl_c, coarse_mask, sigma_c, gradient_noise(fl_c, sigma_c), kCoarseHighpass);
  ShiftEstimate coarse = estimate_shift(sa_c, sb_c, 10, std::min(gt_c.cols, gt_c.rows) / 4);
  if (!coarse.valid)
    return fail(ErrorCode::BadInput, "no common structure between the frames (all dark, or a different scene)");
  // A weak coarse peak (flare over most of the frame leaves little structure on the reduced level) is no
  // measurement of the shift: the tiles then search around zero over a wider window, and if they find
  // nothing either the verdict is undetermined (sigma infinite), never an error.
  const bool coarse_found = coarse.peak >= 0.02;
  if (!coarse_found) coarse = ShiftEstimate{0, 0, coarse.peak, 0.0, true};  // peak ratio 0: no coarse uniqueness to judge
  const int tile_search = coarse_found ? 3 + factor : 4 * (3 + factor);
  const cv::Point2d global(coarse.dx * factor, coarse.dy * factor);
  const cv::Point offset(static_cast<int>(std::lround(global.x)), static_cast<int>(std::lround(global.y)));

  // One ignore mask in scene (GT) coordinates: GT clipping, the region around the GT sources, the light
  // the flare frame adds around them (glare, streaks, brighter ghosts), and the flare frame's clipping
  // moved back by the coarse shift. The flare frame gets the same mask moved forward.
  auto translate = [](const cv::Mat& m, double dx, double dy) {
    cv::Mat out;
    const cv::Mat t = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
    cv::warpAffine(m, out, t, m.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    return out;
  };
  const cv::Mat added = added_light_region(gt_c, fl_c, coarse.dx, coarse.dy, gt_sources, factor);
  const cv::Mat gt_ign_c = gt_sat_c | gt_region_c | added | translate(fl_sat_c, -coarse.dx, -coarse.dy);
  const cv::Mat fl_ign_c = translate(gt_ign_c, coarse.dx, coarse.dy);
  if (factor == 1) r.flare_mask = gt_ign_c.clone();
  else cv::resize(gt_ign_c, r.flare_mask, gt_img.size(), 0, 0, cv::INTER_NEAREST);

  // 2. Textured tiles at full resolution, one per cell of a grid, refined around the coarse shift.
  const int tile = o.tile_size > 0 ? o.tile_size : (std::max(gt_img.cols, gt_img.rows) > 1024 ? 192 : 128);
  const int cells = std::max(2, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(o.max_tiles)))));
  const int margin = 8;
  std::vector<TileShift> tiles;
  cv::Mat tex;  // texture score on the reduced level is enough to choose tiles
  {
    cv::Mat gx, gy;
    cv::Sobel(gt_c, gx, CV_32F, 1, 0);
    cv::Sobel(gt_c, gy, CV_32F, 0, 1);
    tex = gx.mul(gx) + gy.mul(gy);
    tex.setTo(0, gt_ign_c);
  }
  const cv::Rect frame(0, 0, gt_img.cols, gt_img.rows);
  std::vector<cv::Rect> chosen;  // one tile per cell (cells without texture outside the mask have none)
  for (int cy = 0; cy < cells; ++cy)
    for (int cx = 0; cx < cells; ++cx) {
      const cv::Rect cell(cx * gt_img.cols / cells, cy * gt_img.rows / cells, gt_img.cols / cells, gt_img.rows / cells);
      double best = 0;
      cv::Rect best_tile;
      const int stride = std::max(16, tile / 4);
      for (int y = cell.y; y + tile <= cell.y + cell.height + tile / 2; y += stride)
        for (int x = cell.x; x + tile <= cell.x + cell.width + tile / 2; x += stride) {
          cv::Rect t(x, y, tile, tile);
          cv::Rect padded(t.x - margin, t.y - margin, t.width + 2 * margin, t.height + 2 * margin);
          if ((padded & frame) != padded || ((padded + offset) & frame) != padded + offset) continue;
          cv::Rect tc(t.x / factor, t.y / factor, std::max(1, t.width / factor), std::max(1, t.height / factor));
          tc &= cv::Rect(0, 0, tex.cols, tex.rows);
          const double score = cv::sum(tex(tc))[0] * (1.0 - cv::countNonZero(gt_ign_c(tc)) / static_cast<double>(tc.area()));
          if (score > best) { best = score; best_tile = t; }
        }
      if (best > 0) chosen.push_back(best_tile);
    }
  // The chosen tiles at full resolution, in parallel (each is independent; the results keep cell order),
  // in the tiles' band (smooth, highpass); the gradient noise of that band from a few full-resolution strips.
  auto measure_tiles = [&](double smooth, double highpass) {
    const double noise_gt = factor == 1 ? gradient_noise(gt_c, smooth) : strip_noise(gt_img, smooth);
    const double noise_fl = factor == 1 ? gradient_noise(fl_c, smooth) : strip_noise(flare_img, smooth);
    std::vector<ShiftEstimate> out(chosen.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(chosen.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const cv::Rect& t = chosen[static_cast<size_t>(i)];
        const cv::Rect padded(t.x - margin, t.y - margin, tile + 2 * margin, tile + 2 * margin), crop(margin, margin, tile, tile);
        // The flare frame's mask is the GT's moved by the integer offset: the same window of it.
        const cv::Mat ignore = mask_window(gt_ign_c, factor, padded);
        const cv::Mat sa = structure_image(luminance_window(gt_img, padded), ignore, smooth, noise_gt, highpass)(crop).clone();
        const cv::Mat sb = structure_image(luminance_window(flare_img, padded + offset), ignore, smooth, noise_fl, highpass)(crop).clone();
        out[static_cast<size_t>(i)] = estimate_shift(sa, sb, o.upsample, tile_search);
      }
    });
    return out;
  };
  // Tile shifts -> TileShift list and r.tiles; then the motion fit: translation + rotation about the frame
  // centre when enough tiles agree.
  const cv::Point2d centre((gt_img.cols - 1) / 2.0, (gt_img.rows - 1) / 2.0);
  auto fit_tiles = [&](const std::vector<ShiftEstimate>& estimates, std::vector<TileMeasurement>& measured) {
    tiles.clear();
    measured.clear();
    for (size_t i = 0; i < chosen.size(); ++i) {
      const cv::Rect& best_tile = chosen[i];
      const ShiftEstimate& e = estimates[i];
      if (!e.valid || e.peak < 0.05) {
        measured.push_back({best_tile, {}, e.valid ? e.peak : 0.0, TileVerdict::NoPeak});
        continue;
      }
      measured.push_back({best_tile, cv::Point2d(offset.x + e.dx, offset.y + e.dy), e.peak, TileVerdict::Used});
      tiles.push_back({cv::Point2d(best_tile.x + tile / 2.0 - 0.5, best_tile.y + tile / 2.0 - 0.5),
                       cv::Point2d(offset.x + e.dx, offset.y + e.dy), std::min(e.peak, 0.995) / (1.0 - std::min(e.peak, 0.995))});
    }
    MotionFit m;
    if (tiles.size() >= 4) {
      m = fit_motion(tiles, centre, true);
    } else if (!tiles.empty()) {
      m = fit_motion(tiles, centre, false);
    } else {  // nothing measured at full resolution: the coarse shift, with no uncertainty to claim
      m.tx = global.x;
      m.ty = global.y;
      m.sigma_tx = m.sigma_ty = m.sigma_theta = m.sigma_translation = std::numeric_limits<double>::infinity();
    }
    return m;
  };
  const std::vector<ShiftEstimate> fine_estimates = measure_tiles(o.smooth_sigma, o.highpass_sigma);
  MotionFit motion = fit_tiles(fine_estimates, r.tiles);
  // The fine band's extra frequencies can be noise: few photons (the median tile correlation below 0.3,
  // where the advice says "longer exposure"; the few-photon hard case: error 0.13 -> 0.27 px, a false
  // reject), or halved contrast under veiling glare (the tiles scatter: rotation +-0.005 deg). Then the
  // tiles are measured again in the smooth band and the tighter of the two fits is kept.
  const bool fine = o.smooth_sigma != kCoarseSmooth || o.highpass_sigma != kCoarseHighpass;
  if (fine) {
    std::vector<double> peaks;
    for (const auto& e : fine_estimates) if (e.valid) peaks.push_back(e.peak);
    double median_peak = 0;
    if (!peaks.empty()) {
      std::nth_element(peaks.begin(), peaks.begin() + static_cast<long>(peaks.size() / 2), peaks.end());
      median_peak = peaks[peaks.size() / 2];
    }
    const double sigma_rot_deg = motion.sigma_theta * 180.0 / std::numbers::pi;
    if (median_peak < kNoiseLimitedPeak || !(motion.sigma_translation < 0.1 * o.max_shift_px) || !(sigma_rot_deg < 0.25 * o.max_rotation_deg)) {
      std::vector<TileMeasurement> smooth_tiles;
      std::vector<TileShift> fine_tiles = tiles;
      MotionFit smooth = fit_tiles(measure_tiles(kCoarseSmooth, kCoarseHighpass), smooth_tiles);
      const bool noise_limited = median_peak < kNoiseLimitedPeak;
      if (noise_limited || (smooth.sigma_translation <= motion.sigma_translation && smooth.sigma_theta <= motion.sigma_theta)) {
        motion = smooth;
        r.tiles = std::move(smooth_tiles);
      } else {
        tiles = std::move(fine_tiles);
      }
    }
  }

  if (!coarse_found && tiles.empty())  // neither level found common structure: no measurement to speak of
    return fail(ErrorCode::BadInput, "no common structure between the frames (all dark, flat, or a different scene)");

  r.dx = motion.tx;
  r.dy = motion.ty;
  r.rotation_deg = motion.theta * 180.0 / std::numbers::pi;
  r.tiles_used = motion.inliers;
  for (size_t i = 0, k = 0; i < r.tiles.size(); ++i) {  // the measured tiles, in the order `tiles` has them
    if (r.tiles[i].verdict == TileVerdict::NoPeak) continue;
    if (k < motion.inlier.size() && !motion.inlier[k]) r.tiles[i].verdict = TileVerdict::Outlier;
    ++k;
  }
  r.residual_px = motion.residual;

  // 4. Scene change: structure that differs outside the flare region after alignment.
  if (o.detect_scene_change) {
    SceneChangeInput in{gt_c, fl_c, gt_ign_c, fl_ign_c, r.dx / factor, r.dy / factor, motion.theta, sigma_c, 16, {}, {}};
    for (const auto& s : gt_sources) {
      in.sources.emplace_back(s.x_px / factor, s.y_px / factor);
      in.halo_radius.push_back(2.5 * (10 * scale + 3.0 * std::sqrt(s.area_px)) / factor);  // 2.5x the flare mask
    }
    SceneChange sc = detect_scene_change(in);
    r.scene_change = sc.changed;
    r.changed_fraction = sc.changed_fraction;
    for (const auto& box : sc.regions)
      r.changed_regions.emplace_back(box.x * factor, box.y * factor, box.width * factor, box.height * factor);
  }

  // 5. Confidence: correlation quality, agreement of the tiles, uniqueness of the peak.
  const double agreement = tiles.empty() ? 0.3 : std::exp(-motion.residual / 0.05);
  const double coverage = std::min(1.0, motion.inliers / 6.0);
  const double uniqueness = std::clamp((coarse.peak_ratio - 1.0) / 0.5, 0.0, 1.0);
  const double strength = std::clamp(coarse.peak / 0.3, 0.0, 1.0);
  r.confidence = std::clamp(agreement * (0.4 + 0.6 * coverage) * (0.5 + 0.5 * uniqueness) * (0.5 + 0.5 * strength), 0.0, 1.0);

  // 6. Verdict: the motion's uncertainty interval against the limits.
  VerdictEvidence evidence{motion, tiles.size() >= 4, coarse.peak_ratio, 0.0, flare_clipped};
  {
    std::vector<double> peaks;
    for (const auto& t : r.tiles) if (t.verdict != TileVerdict::NoPeak) peaks.push_back(t.peak);
    if (!peaks.empty()) {
      std::nth_element(peaks.begin(), peaks.begin() + static_cast<long>(peaks.size() / 2), peaks.end());
      evidence.median_tile_peak = peaks[peaks.size() / 2];
    }
  }
  to_full_resolution(r, evidence.motion, gt_sources, reduce);
  decide_verdict(r, o, evidence, gt_settings, flare_settings);
  r.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace flarerig
