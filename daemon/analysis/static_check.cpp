// Pipeline: masks -> global search with a significance test on a reduced level -> the pooled, noise-weighted
// fit of translation + rotation over every usable full-resolution pixel -> scene-change cells -> verdict (sigma).
#include "daemon/analysis/static_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <numbers>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/defocused_blobs.h"
#include "daemon/analysis/motion_fit.h"
#include "daemon/analysis/reduced_level.h"
#include "daemon/analysis/scene_change.h"
#include "daemon/analysis/static_check_input.h"
#include "daemon/analysis/static_motion.h"
#include "daemon/analysis/static_verdict.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

// The reduced level's smoothing for the scene-change cells: noise and aliasing of the reduction do not count.
constexpr double kCoarseSmooth = 1.0;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Where the flare frame (moved back by the coarse shift) is clearly brighter than the GT, in regions
// connected to a GT light source: glare, streaks, ghosts made brighter by the degradation.
cv::Mat added_light_region(const cv::Mat& gt, const cv::Mat& fl, double dx, double dy,
                           const std::vector<LightSource>& sources, int factor) {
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
    for (int x = 0; x < labels.cols; ++x)
      if (sd8[x] && l[x] > 0) keep[static_cast<size_t>(l[x])] = 255;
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
  r.crb_px *= u;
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
    cv::resize(r.flare_mask, r.flare_mask, cv::Size(r.flare_mask.cols * reduce, r.flare_mask.rows * reduce), 0, 0,
               cv::INTER_NEAREST);
}

}  // namespace

std::string describe_settings_difference(const ExposureSettings& a, const ExposureSettings& b) {
  std::string out;
  auto add = [&](const std::string& s) { out += (out.empty() ? "" : ", ") + s; };
  if (a.iso != b.iso) add(fmt::format("ISO {} -> {}", a.iso, b.iso));
  if (std::abs(a.shutter_s - b.shutter_s) > 1e-9 * std::max(a.shutter_s, b.shutter_s))
    add(fmt::format("shutter {:g}s -> {:g}s", a.shutter_s, b.shutter_s));
  if (std::abs(a.aperture_f - b.aperture_f) > 1e-6)
    add(fmt::format("aperture f/{:g} -> f/{:g}", a.aperture_f, b.aperture_f));
  if (std::abs(a.focal_length_mm - b.focal_length_mm) > 1e-6)
    add(fmt::format("focal length {:g}mm -> {:g}mm", a.focal_length_mm, b.focal_length_mm));
  if (a.white_balance != b.white_balance) add("white balance " + a.white_balance + " -> " + b.white_balance);
  return out;
}

Result<StaticCheckResult> check_static(const cv::Mat& gt_img, const cv::Mat& flare_img, const StaticCheckOptions& o,
                                       const ExposureSettings* gt_settings, const ExposureSettings* flare_settings) {
  return check_static_at_reduction(gt_img, flare_img, 1, o, gt_settings, flare_settings);
}

Result<StaticCheckResult> check_static_at_reduction(const cv::Mat& gt_img, const cv::Mat& flare_img, int reduce,
                                                    const StaticCheckOptions& o, const ExposureSettings* gt_settings,
                                                    const ExposureSettings* flare_settings) {
  const auto t0 = std::chrono::steady_clock::now();
  if (reduce < 1) return fail(ErrorCode::BadInput, fmt::format("decode reduction must be >= 1, got {}", reduce));
  if (gt_img.empty() || flare_img.empty()) return fail(ErrorCode::BadInput, "empty image");
  if (gt_img.size() != flare_img.size())
    return fail(ErrorCode::BadInput, fmt::format("size mismatch: GT is {}x{}, flare is {}x{}", gt_img.cols, gt_img.rows,
                                                 flare_img.cols, flare_img.rows));
  if (std::min(gt_img.cols, gt_img.rows) < 64)
    return fail(ErrorCode::BadInput, "images smaller than 64 px cannot be checked");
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
  const cv::Mat gt_sat_c = saturation_mask(gt_level.max, 0.98, sat_margin_c),
                fl_sat_c = saturation_mask(fl_level.max, 0.98, sat_margin_c);
  // Flare comes from the sources that clip (street lights, lamps): a lit window at half of white is scene,
  // and masking a disc around every bright window would leave a bright city nothing to align.
  std::vector<LightSource> flaring_c, flaring;
  for (size_t i = 0; i < sources_c.size(); ++i)
    if (gt_sources[i].saturated) {
      flaring_c.push_back(sources_c[i]);
      flaring.push_back(gt_sources[i]);
    }
  const cv::Mat gt_region_c = flare_region_mask(gt_c.size(), flaring_c, 10 * scale / factor, 3.0);

  // 1. Global search on the reduced level (any shift up to ~1/4 frame): masked NCC, each frame masked by
  //    its own clipping and the region around the GT's sources, with a significance test. No significant
  //    peak: the frame holds too little structure to search; the fit then starts from zero (a tripod).
  const cv::Mat coarse_mask = gt_sat_c | fl_sat_c | gt_region_c;
  const double flare_clipped = cv::countNonZero(fl_level.mean >= 0.98) / static_cast<double>(fl_c.total());
  // A frame clipped (nearly) everywhere has nothing left to align: no measurement, and the advice says why.
  if (flare_clipped > 0.5 && cv::countNonZero(coarse_mask) >= 0.99 * static_cast<double>(coarse_mask.total())) {
    r.flare_mask = cv::Mat(gt_img.size(), CV_8U, cv::Scalar(255));
    VerdictEvidence none;
    none.motion.sigma_tx = none.motion.sigma_ty = none.motion.sigma_theta = none.motion.sigma_translation = kInf;
    none.flare_clipped_fraction = flare_clipped;
    r.crb_px = r.crb_rotation_deg = kInf;
    to_full_resolution(r, none.motion, gt_sources, reduce);
    decide_verdict(r, o, none, gt_settings, flare_settings);
    r.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
  {  // A frame without any structure at all (flat, or a different exposure of nothing) is bad input.
    cv::Scalar m, sd;
    cv::meanStdDev(gt_c, m, sd, coarse_mask == 0);
    if (!(sd[0] > 1e-5 * (std::abs(m[0]) + 1e-6)))
      return fail(ErrorCode::BadInput, "no common structure between the frames (the GT is flat)");
  }
  // Defocused blobs off the sources (ghosts, bokeh) are in both frames but move against the scene: never
  // read the camera's motion from them.
  const cv::Mat blobs_c = defocused_blob_mask(gt_c, gt_sat_c | gt_region_c);
  const CoarseMotion coarse = estimate_coarse_motion(gt_c, fl_c, (gt_sat_c | gt_region_c | blobs_c) == 0,
                                                     (fl_sat_c | gt_region_c | blobs_c) == 0);
  r.search_significance = coarse.search.significance;
  r.search_locked = coarse.locked;

  // 2. One ignore mask in scene (GT) coordinates: GT clipping, the region around the GT sources, the light
  //    the flare frame adds around them (glare, streaks, brighter ghosts), and the flare frame's clipping
  //    moved back by the coarse shift.
  auto translate = [](const cv::Mat& m, double dx, double dy) {
    cv::Mat out;
    const cv::Mat t = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
    cv::warpAffine(m, out, t, m.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    return out;
  };
  const cv::Mat added = added_light_region(gt_c, fl_c, coarse.shift.x, coarse.shift.y, flaring, factor);
  // The scene-change cells get it without the defocused blobs: a car's smooth body is a blob too, and its
  // moving is exactly what they must see (the motion fit must not read it, which is what the blobs are for).
  const cv::Mat scene_ign_c = gt_sat_c | gt_region_c | added | translate(fl_sat_c, -coarse.shift.x, -coarse.shift.y);
  const cv::Mat gt_ign_c = scene_ign_c | blobs_c;
  const cv::Mat fl_ign_c = translate(scene_ign_c, coarse.shift.x, coarse.shift.y);
  if (factor == 1)
    r.flare_mask = scene_ign_c.clone();
  else
    cv::resize(scene_ign_c, r.flare_mask, gt_img.size(), 0, 0, cv::INTER_NEAREST);

  // 3. The motion from every usable pixel at full resolution, weighted by the sensor noise.
  const FineMotion fine =
      estimate_fine_motion(gt_img, flare_img, gt_ign_c, factor, coarse.shift * factor, coarse.theta, coarse.locked, o);
  // No full-resolution band could measure (night frames below a few photons per pixel): the level's own
  // fit, whose block-averaging is a wider band still, is the measurement, with the widest band's floor.
  constexpr double kLevelFloorScale = 5.3;
  const bool from_level = !fine.fit.valid && coarse.locked && coarse.level_fit.valid;
  const PooledAlignment fit = from_level ? level_fit_at_full_resolution(coarse.level_fit, factor) : fine.fit;
  const double floor_px = from_level ? kLevelFloorScale * o.sigma_floor_px : fine.floor_px;
  r.gt_noise = fine.gt_noise;
  r.flare_noise = fine.flare_noise;
  r.band_smooth_sigma = from_level ? factor * 1.0 : fine.band.smooth_sigma;
  r.band_highpass_sigma = from_level ? factor * 3.0 : fine.band.highpass_sigma;
  MotionFit motion;
  if (fit.valid) {
    motion.tx = fit.tx;
    motion.ty = fit.ty;
    motion.theta = fit.theta;
    motion.sigma_tx = fit.sigma_tx;
    motion.sigma_ty = fit.sigma_ty;
    motion.sigma_theta = fit.sigma_theta;
    motion.sigma_translation = fit.sigma_translation;
    motion.inliers = fit.blocks_used;
    r.crb_px = fit.crb_translation;
    r.crb_rotation_deg = fit.crb_theta * 180.0 / std::numbers::pi;
    r.signal_fraction = fit.signal_fraction;
    r.pixels_used = fit.pixels_used;
  } else {  // no measurement: the search's answer (or zero), with no uncertainty to claim
    motion.tx = coarse.shift.x * factor;
    motion.ty = coarse.shift.y * factor;
    motion.sigma_tx = motion.sigma_ty = motion.sigma_theta = motion.sigma_translation = kInf;
    r.crb_px = r.crb_rotation_deg = kInf;
  }
  r.dx = motion.tx;
  r.dy = motion.ty;
  r.rotation_deg = motion.theta * 180.0 / std::numbers::pi;
  double sq = 0;
  for (const auto& b : fit.blocks) {
    const bool used = b.robust_weight >= 0.5;
    const cv::Point2d at(b.rect.x + b.rect.width / 2.0 - (gt_img.cols - 1) / 2.0,
                         b.rect.y + b.rect.height / 2.0 - (gt_img.rows - 1) / 2.0);
    const cv::Point2d expected(motion.tx - motion.theta * at.y, motion.ty + motion.theta * at.x);
    r.tiles.push_back({b.rect, b.shift, b.signal_fraction,
                       used                                              ? TileVerdict::Used
                       : b.robust_weight > 0 || b.signal_fraction > 0.05 ? TileVerdict::Outlier
                                                                         : TileVerdict::NoPeak});
    r.tiles_used += used;
    if (used)
      sq += (b.shift.x - expected.x) * (b.shift.x - expected.x) + (b.shift.y - expected.y) * (b.shift.y - expected.y);
  }
  r.residual_px = r.tiles_used > 0 ? std::sqrt(sq / r.tiles_used) : 0.0;

  // 4. Scene change: structure that differs outside the flare region after alignment.
  if (o.detect_scene_change) {
    SceneChangeInput in{gt_c,          fl_c, scene_ign_c, fl_ign_c, r.dx / factor, r.dy / factor, motion.theta,
                        kCoarseSmooth, 16,   {},          {}};
    for (const auto& s : flaring) {
      in.sources.emplace_back(s.x_px / factor, s.y_px / factor);
      in.halo_radius.push_back(2.5 * (10 * scale + 3.0 * std::sqrt(s.area_px)) / factor);  // 2.5x the flare mask
    }
    SceneChange sc = detect_scene_change(in);
    r.scene_change = sc.changed;
    r.changed_fraction = sc.changed_fraction;
    for (const auto& box : sc.regions)
      r.changed_regions.emplace_back(box.x * factor, box.y * factor, box.width * factor, box.height * factor);
  }

  // 5. Confidence (reported, not gating): how far the search's peak stands out, how many blocks agree,
  //    how much of their gradient energy is signal.
  const double strength =
      std::clamp((coarse.search.significance - o.min_significance) / (2 * o.min_significance), 0.0, 1.0);
  const double coverage = std::min(1.0, fit.blocks_used / 12.0);
  const double uniqueness = std::clamp((coarse.search.peak_ratio - 1.0) / 0.5, 0.0, 1.0);
  r.confidence = fit.valid ? std::clamp((0.4 + 0.6 * strength) * (0.4 + 0.6 * coverage) * (0.5 + 0.5 * uniqueness) *
                                            (0.3 + 0.7 * r.signal_fraction),
                                        0.0, 1.0)
                           : 0.0;

  // 6. Verdict: the motion's uncertainty interval against the limits.
  VerdictEvidence evidence{motion, fit.valid && std::isfinite(fit.sigma_theta),
                           coarse.locked ? coarse.search.peak_ratio : 0.0, r.signal_fraction, flare_clipped};
  evidence.search_locked = coarse.locked;
  evidence.noise_limited = fine.noise_limited && !from_level;
  evidence.crb_px = r.crb_px;
  evidence.floor_px = floor_px * reduce;
  evidence.corner_radius_px = 0.5 * std::hypot(gt_img.cols - 1.0, gt_img.rows - 1.0) * reduce;
  to_full_resolution(r, evidence.motion, gt_sources, reduce);
  decide_verdict(r, o, evidence, gt_settings, flare_settings);
  r.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace flarerig
