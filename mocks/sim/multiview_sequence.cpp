// One world, V poses along a slider, the splat renderer and the sensor; the truth is the same world and
// reference pose with no ghost specs, rendered without noise.
#include "mocks/sim/multiview_sequence.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/sensor.h"
#include "daemon/optics/slider_scene.h"

namespace flarerig::sim {
namespace {

double psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region) {
  cv::Mat d;
  cv::subtract(a, b, d, cv::noArray(), CV_64F);
  d = d.mul(d);
  const double n = cv::countNonZero(region) * static_cast<double>(a.channels());
  if (n == 0) return 0;
  const cv::Scalar s = cv::sum(d.setTo(0, ~region));
  const double mse = (s[0] + s[1] + s[2] + s[3]) / n;
  return mse > 0 ? 10 * std::log10(1.0 / mse) : 200.0;
}

double luminance_sum(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region) {
  cv::Mat d;
  cv::subtract(a, b, d, cv::noArray(), CV_64F);
  const cv::Scalar s = cv::sum(d.setTo(0, ~region));
  return 0.0722 * s[0] + 0.7152 * s[1] + 0.2126 * s[2];  // BGR, Rec. 709
}

}  // namespace

SimSequence render_sequence(const SequenceSpec& spec) {
  optics::SceneOptions so;
  so.size = spec.size;
  so.seed = spec.seed;
  so.light_sources = spec.light_sources;
  so.source_flux = spec.source_flux;
  so.brightness = spec.brightness;
  SimSequence out;
  out.reference = spec.reference >= 0 ? spec.reference : spec.views / 2;
  const bool slider = spec.slider_step_mm > 0;
  if (slider) {
    optics::SliderSceneOptions slider_options;
    slider_options.near_depth_m = spec.near_depth_m;
    // The near layer is drawn wide enough for the farthest view from the reference (and a step more).
    slider_options.max_slider_mm = spec.slider_step_mm * (std::max(out.reference, spec.views - 1 - out.reference) + 1);
    out.world = optics::make_slider_scene(so, slider_options);
  } else {
    out.world = optics::make_night_scene(so);
  }
  out.world.ghost_centre_offset = spec.decentre;
  out.world.lens = *optics::lens_preset(spec.lens, spec.seed);
  out.settings = {400, 0.25, 8.0, 35.0, "daylight"};
  const optics::PsfSet psf = optics::make_psf_set(out.world.lens, {});
  for (int i = 0; i < spec.views; ++i) {
    const double dx = (i - out.reference) * spec.step_px;
    const optics::Pose pose{dx, spec.slope * dx, 0};
    optics::SensorModel sensor;
    sensor.noise_scale = spec.noise_scale * (i == spec.noisy_view ? spec.noisy_view_scale : 1.0);
    optics::SceneFaults f;
    f.pose = pose;
    out.poses.push_back(pose);
    optics::SimWorld at = out.world;
    at.slider_mm =
        slider ? (i - out.reference) * spec.slider_step_mm : 0;  // the reference at 0: its truth is the world as made
    out.slider_mm.push_back(at.slider_mm);
    out.views.push_back(optics::expose(optics::render_splat(at, psf, f), out.settings, sensor,
                                       spec.seed * 101 + static_cast<std::uint64_t>(i)));
  }
  optics::SimWorld bare = out.world;
  bare.ghosts.clear();
  optics::SensorModel noiseless;
  noiseless.noise_scale = 0;
  optics::SceneFaults ref_pose;
  ref_pose.pose = out.poses[static_cast<size_t>(out.reference)];
  out.truth = optics::expose(optics::render_splat(bare, psf, ref_pose), out.settings, noiseless, 1);

  // The reference's ghosts: its posed sources through the decentred centre (every disc reaching the frame).
  std::vector<cv::Point2d> sources;
  std::vector<cv::Vec3d> fluxes;
  for (const auto& s : out.world.sources)
    sources.push_back(optics::apply_pose(ref_pose.pose, {s.x, s.y}, out.world.centre())), fluxes.push_back(s.flux);
  out.reference_ghosts = ghost_truth(sources, out.world.ghosts, out.world.ghost_centre(), spec.size, fluxes);
  out.ghost_region = cv::Mat::zeros(spec.size, CV_8U);
  for (const auto& g : out.reference_ghosts)
    cv::circle(out.ghost_region,
               cv::Point(static_cast<int>(std::lround(g.at.x)), static_cast<int>(std::lround(g.at.y))),
               static_cast<int>(std::ceil(g.radius_px + 2)), cv::Scalar(255), cv::FILLED);
  // translate_band_limited pads by reflection, but a view's padded strip maps outside the reference;
  // only the DFT's own edge ringing is left out of the score.
  const int mx = 8, my = 8;
  out.scored_region = cv::Mat::zeros(spec.size, CV_8U);
  const cv::Rect inner(mx, my, spec.size.width - 2 * mx, spec.size.height - 2 * my);
  if (inner.width > 0 && inner.height > 0) out.scored_region(inner).setTo(255);
  return out;
}

FusionScore score_fusion(const SimSequence& s, const cv::Mat& fused) {
  FusionScore out;
  const cv::Mat& ref = s.views[static_cast<size_t>(s.reference)];
  const cv::Mat inside = s.ghost_region;
  cv::Mat near;
  cv::dilate(s.ghost_region, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
  const cv::Mat outside = ~near & s.scored_region;
  out.ghost_pixels = cv::countNonZero(inside);
  out.psnr_ghost_before = psnr(ref, s.truth, inside);
  out.psnr_ghost_after = psnr(fused, s.truth, inside);
  const double excess = luminance_sum(ref, s.truth, inside);
  out.residual_ghost_energy = excess > 0 ? luminance_sum(fused, s.truth, inside) / excess : 0;
  out.psnr_outside_before = psnr(ref, s.truth, outside);
  out.psnr_outside_after = psnr(fused, s.truth, outside);
  out.psnr_outside_vs_reference = psnr(fused, ref, outside);
  return out;
}

}  // namespace flarerig::sim
