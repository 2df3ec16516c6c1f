// Static / moved / undetermined from interval bounds |x| +- k sigma against each limit, with a reason and advice.
#include "daemon/analysis/static_verdict.h"

#include <cmath>
#include <fmt/format.h>
#include <numbers>

namespace flarerig {
namespace {

// Which side of `limit` the interval [value - k sigma, value + k sigma] lies (value >= 0).
StaticVerdict against_limit(double value, double sigma, double k, double limit) {
  if (value + k * sigma < limit) return StaticVerdict::Static;
  if (value - k * sigma > limit) return StaticVerdict::Moved;
  return StaticVerdict::Undetermined;
}

}  // namespace

const char* to_string(StaticVerdict v) {
  switch (v) {
    case StaticVerdict::Static:
      return "static";
    case StaticVerdict::Moved:
      return "moved";
    case StaticVerdict::Undetermined:
      return "undetermined";
  }
  return "undetermined";
}

void decide_verdict(StaticCheckResult& r, const StaticCheckOptions& o, const VerdictEvidence& e,
                    const ExposureSettings* gt_settings, const ExposureSettings* flare_settings) {
  const double floor = e.floor_px >= 0 ? e.floor_px : o.sigma_floor_px;
  r.sigma_px = std::hypot(e.motion.sigma_translation, floor);
  // Rotation about the centre: the floor spread over the tiles' lever arm would be a guess; the
  // statistical error alone (the floor is common to all tiles: a shift, not a rotation).
  r.sigma_rotation_deg = e.rotation_fitted ? e.motion.sigma_theta * 180.0 / std::numbers::pi : 0.0;
  const double k = o.k_sigma;
  const double shift = std::hypot(r.dx, r.dy);
  const StaticVerdict by_shift = against_limit(shift, r.sigma_px, k, o.max_shift_px);
  // A rotation about the centre moves a pixel at radius R by R * theta: one that moves no corner by more
  // than the shift limit keeps every pixel of the pair inside it, whatever max_rotation_deg says. On a
  // 1024x683 frame that is 0.023 deg, on 384x256 0.062 deg; at 24 MP the 0.01 deg limit is the tighter.
  const double rotation_limit =
      e.corner_radius_px > 0
          ? std::max(o.max_rotation_deg, o.max_shift_px / e.corner_radius_px * 180.0 / std::numbers::pi)
          : o.max_rotation_deg;
  const StaticVerdict by_rotation = against_limit(std::abs(r.rotation_deg), r.sigma_rotation_deg, k, rotation_limit);
  const bool ambiguous = e.coarse_peak_ratio > 0 && e.coarse_peak_ratio < 1.02;

  std::string moved, open;
  auto add = [](std::string& to, const std::string& s) { to += (to.empty() ? "" : "; ") + s; };
  const std::string shift_text = fmt::format("{:.3f} +- {:.3f} px", shift, r.sigma_px);
  if (by_shift == StaticVerdict::Moved)
    add(moved, fmt::format("camera moved {} (limit {:g})", shift_text, o.max_shift_px));
  if (by_shift == StaticVerdict::Undetermined) {
    if (std::isfinite(r.sigma_px))
      add(open, fmt::format("shift {} is within {:g} sigma of the {:g} px limit", shift_text, k, o.max_shift_px));
    else if (e.flare_clipped_fraction > 0.5)
      add(open, fmt::format("no measurement: the flare frame is clipped over {:.0f} % of its area",
                            100 * e.flare_clipped_fraction));
    else if (!e.search_locked || e.noise_limited)
      add(open, "no measurement: the frames hold too little structure above their noise to measure the shift");
    else
      add(open, "too few textured blocks outside the flare to measure the shift's uncertainty");
  }
  const std::string rot_text = fmt::format("{:.4f} +- {:.4f} deg", std::abs(r.rotation_deg), r.sigma_rotation_deg);
  if (by_rotation == StaticVerdict::Moved)
    add(moved, fmt::format("camera rotated {} (limit {:.4g})", rot_text, rotation_limit));
  if (by_rotation == StaticVerdict::Undetermined)
    add(open, fmt::format("rotation {} is within {:g} sigma of the {:.4g} deg limit", rot_text, k, rotation_limit));
  if (ambiguous && moved.empty())
    add(open,
        fmt::format("the coarse alignment is ambiguous (peak ratio {:.3f}: repetitive texture)", e.coarse_peak_ratio));
  r.motion_verdict = !moved.empty()  ? StaticVerdict::Moved
                     : !open.empty() ? StaticVerdict::Undetermined
                                     : StaticVerdict::Static;

  if (gt_settings && flare_settings && !(*gt_settings == *flare_settings)) r.settings_match = false;
  if (r.scene_change) add(moved, fmt::format("scene changed in {:.1f}% of the frame", 100 * r.changed_fraction));
  if (!r.settings_match)
    add(moved, "exposure settings changed: " + describe_settings_difference(*gt_settings, *flare_settings));

  r.advice.clear();
  if (!moved.empty()) {
    r.verdict = StaticVerdict::Moved;
    r.reason = moved;
  } else if (!open.empty()) {
    r.verdict = StaticVerdict::Undetermined;
    r.reason = open;
    // What limits the measurement decides what helps.
    if (e.flare_clipped_fraction > 0.5)
      r.advice = fmt::format(
          "expose shorter: the flare frame is clipped over {:.0f} % of its area, which leaves too little to align; "
          "retake the GT and the flare shot at the shorter exposure (their settings must match)",
          100 * e.flare_clipped_fraction);
    else if (!std::isfinite(r.sigma_px) && (!e.search_locked || e.noise_limited))
      r.advice =
          "use a longer exposure (more light per pixel) or aim at more texture: the frames are mostly noise, "
          "so no shift can be measured; then retake the GT and the flare shot at the new settings";
    else if (e.motion.inliers < 6)
      r.advice = fmt::format(
          "put more texture in frame: only {} textured blocks outside the flare carry the measurement "
          "(aim at facades, trees, pavement; keep the flare off most of the frame); then retake the flare shot",
          e.motion.inliers);
    else if (e.median_tile_peak < 0.3)
      r.advice =
          e.crb_px > 0 && std::isfinite(e.crb_px)
              ? fmt::format(
                    "use a longer exposure (more light per pixel): the frames are noise-limited (median block {:.0f} % "
                    "signal; the shift cannot be measured better than +-{:.3f} px at this light); then retake the "
                    "GT and the flare shot at the new settings",
                    100 * e.median_tile_peak, e.crb_px)
              : fmt::format(
                    "use a longer exposure (more light per pixel): the frames are noise-limited (median block "
                    "{:.0f} % signal); then retake the flare shot",
                    100 * e.median_tile_peak);
    else if (ambiguous)
      r.advice = "include structure that does not repeat (the window grid aliases); then retake the flare shot";
    else
      r.advice = "retake the flare shot: the motion is too close to the limit to call (check the tripod)";
  } else {
    r.verdict = StaticVerdict::Static;
    r.reason.clear();
  }
  r.is_static = r.verdict == StaticVerdict::Static;
}

}  // namespace flarerig
