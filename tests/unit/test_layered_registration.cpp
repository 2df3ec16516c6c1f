// Per-layer registration for near scenes (issue #15 part 4's open limit): the sim's slider scene puts
// facades at 6 m on both sides of a skyline at 300 m; with 40 mm slider steps (f = 996 px) the facades
// move by f t / Z = 6.6 px per view against the skyline (0.13 px), on top of the pose's 45 px shift of
// the whole frame. One homography blurs one of the layers in the fused view; a homography per layer does
// not. A distant scene registers exactly as with one homography.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/multiview_fusion.h"
#include "daemon/analysis/view_registration.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/multiview_sequence.h"
#include "daemon/optics/slider_scene.h"

namespace flarerig {
namespace {

std::vector<FusionView> as_views(const sim::SimSequence& s) {
  std::vector<FusionView> out;
  for (size_t i = 0; i < s.views.size(); ++i) out.push_back({"view " + std::to_string(i), s.views[i], s.settings});
  return out;
}

sim::SequenceSpec near_spec() {
  sim::SequenceSpec spec;
  spec.slider_step_mm = 40;
  spec.light_sources = 12;  // make_slider_scene keeps only the skyline's lamps in the gap between the facades
  return spec;
}

const sim::SimSequence& near_sequence() {
  static const sim::SimSequence s = sim::render_sequence(near_spec());
  return s;
}

// The centre shift (view -> reference) a layer at `depth_m` has in view i: view(x) = scene(x - pose - parallax).
cv::Point2d expected_shift(const sim::SimSequence& s, size_t i, double depth_m) {
  optics::SimWorld at = s.world;
  at.slider_mm = s.slider_mm[i];
  const cv::Point2d p = optics::parallax_px(at, depth_m);
  return {-(s.poses[i].dx + p.x), -(s.poses[i].dy + p.y)};
}

ViewRegistrationOptions layered() {
  ViewRegistrationOptions o;
  o.max_layers = ViewRegistrationOptions::kAutoLayers;
  return o;
}

TEST(ViewRegistration, LayersAutoOnADistantSceneIsTheOneHomography) {
  sim::SequenceSpec spec;
  spec.views = 3;
  const sim::SimSequence s = sim::render_sequence(spec);
  const cv::Mat ref = to_luminance(s.views[static_cast<size_t>(s.reference)]);
  for (size_t i = 0; i < s.views.size(); ++i) {
    if (static_cast<int>(i) == s.reference) continue;
    const cv::Mat view = to_luminance(s.views[i]);
    auto one = register_view(ref, view, "view", {});
    auto autol = register_view(ref, view, "view", layered());
    ASSERT_TRUE(one && autol);
    EXPECT_EQ(autol->layer_count(), 1) << "view " << i;
    EXPECT_TRUE(autol->labels.empty());
    EXPECT_EQ(cv::norm(cv::Mat(one->view_to_reference), cv::Mat(autol->view_to_reference), cv::NORM_INF), 0.0)
        << "view " << i;
    EXPECT_EQ(one->inliers, autol->inliers);
    // And the warp is cv::warpPerspective's, bit for bit.
    cv::Mat direct;
    cv::warpPerspective(s.views[i], direct, cv::Mat(one->view_to_reference), ref.size(), cv::INTER_LANCZOS4,
                        cv::BORDER_CONSTANT);
    EXPECT_EQ(cv::norm(direct, warp_to_reference(s.views[i], *autol, ref.size(), cv::INTER_LANCZOS4), cv::NORM_INF),
              0.0);
  }
}

TEST(ViewRegistration, NearFacadesGetAHomographyAndPixelsOfTheirOwn) {
  const sim::SimSequence& s = near_sequence();
  ASSERT_EQ(s.world.layers.size(), 2u);
  const double far_z = s.world.layers[0].depth_m, near_z = s.world.layers[1].depth_m;
  const cv::Mat ref = to_luminance(s.views[static_cast<size_t>(s.reference)]);
  const cv::Size size = ref.size();
  // Where the reference (slider 0, pose 0) shows each layer, well inside it (a label may err by its
  // window at a layer's edge, and the far layer behind a facade edge is occluded in some views).
  const auto& near_layer = s.world.layers[1];
  cv::Mat near_truth = near_layer.alpha(cv::Rect(near_layer.margin_px, 0, size.width, size.height)) > 0.5,
          far_truth = ~near_truth;
  const cv::Mat inner = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(25, 25));
  cv::erode(near_truth, near_truth, inner);
  cv::erode(far_truth, far_truth, inner);
  // Textured far pixels only: the sky above the facades is flat, and flat pixels go to the dominant layer
  // whichever it is (every warp fits them equally).
  cv::Mat gx, gy, grad;
  cv::Sobel(registration_image(ref, 1.0), gx, CV_32F, 1, 0);
  cv::Sobel(registration_image(ref, 1.0), gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, grad);
  cv::boxFilter(grad, grad, CV_32F, cv::Size(7, 7));
  cv::Scalar mean, sd;
  cv::meanStdDev(grad, mean, sd);
  const cv::Mat textured = grad > mean[0];
  std::printf(
      "view  layers  shift x (far expected, near expected)          inliers  frame%%   near px labelled near  far px "
      "labelled far\n");
  for (size_t i = 0; i < s.views.size(); ++i) {
    if (static_cast<int>(i) == s.reference) continue;
    const cv::Mat view = to_luminance(s.views[i]);
    auto one = register_view(ref, view, "view " + std::to_string(i), {});
    ASSERT_TRUE(one) << one.error().describe();
    EXPECT_EQ(one->layer_count(), 1);
    auto r = register_view(ref, view, "view " + std::to_string(i), layered());
    ASSERT_TRUE(r) << r.error().describe();
    ASSERT_EQ(r->layer_count(), 2) << "view " << i << ": the skyline and the facades";
    const cv::Point2d far_e = expected_shift(s, i, far_z), near_e = expected_shift(s, i, near_z);
    // Which found layer is which depth: the nearer expected shift.
    const size_t near_j = cv::norm(r->layers[1].centre_shift - near_e) < cv::norm(r->layers[0].centre_shift - near_e)
                              ? 1
                              : 0,
                 far_j = 1 - near_j;
    // The shift of each layer where it is: the skyline at the frame centre (the gap), the facades at the
    // left one's middle (the centre is between the facades: a homography fitted on them extrapolates
    // there). Measured: the skyline 0.09-0.38 px off, the facades 0.1-1.0 px (worst on the left facade
    // in the views left of the reference) — not the 0.03 px of a distant scene, an open problem
    // (docs/reflective.md); 1.2 px still fails a layer that is the other one's (6.6 px per view apart).
    auto shift_at = [](const cv::Matx33d& h, cv::Point2d p) {
      const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1);
      return cv::Point2d(q[0] / q[2] - p.x, q[1] / q[2] - p.y);
    };
    const cv::Point2d centre(size.width / 2.0, size.height / 2.0), facade(0.12 * size.width, 0.65 * size.height);
    const cv::Point2d far_got = shift_at(r->layers[far_j].view_to_reference, centre),
                      near_got = shift_at(r->layers[near_j].view_to_reference, facade);
    std::printf("      at their pixels: skyline %+.3f %+.3f px off, facades %+.3f %+.3f px off\n", far_got.x - far_e.x,
                far_got.y - far_e.y, near_got.x - near_e.x, near_got.y - near_e.y);
    EXPECT_LT(cv::norm(far_got - far_e), 0.5) << "view " << i << " skyline " << far_got << " vs " << far_e;
    EXPECT_LT(cv::norm(near_got - near_e), 1.2) << "view " << i << " facades " << near_got << " vs " << near_e;
    const double near_ok = cv::countNonZero((r->labels == static_cast<int>(near_j)) & near_truth) /
                           static_cast<double>(cv::countNonZero(near_truth));
    const cv::Mat far_scored = far_truth & textured;
    const double far_ok = cv::countNonZero((r->labels == static_cast<int>(far_j)) & far_scored) /
                          static_cast<double>(cv::countNonZero(far_scored));
    for (size_t j = 0; j < 2; ++j)
      std::printf("%4zu  %6d  %-5s%s %8.3f %8.3f (%8.3f, %8.3f)  %7d  %5.1f  %s\n", i, r->layer_count(),
                  j == near_j ? "near" : "far", r->layers[j].ecc_refined ? "+ecc" : "    ", r->layers[j].centre_shift.x,
                  r->layers[j].centre_shift.y, (j == near_j ? near_e : far_e).x, (j == near_j ? near_e : far_e).y,
                  r->layers[j].inliers, 100 * r->layers[j].frame_fraction,
                  j == 0 ? cv::format("%21.1f%%  %18.1f%%", 100 * near_ok, 100 * far_ok).c_str() : "");
    // Measured 76-89 % of the facades' pixels (their windows are 15-20 px flat rectangles: inside,
    // every warp fits and the dominant skyline keeps them, harmlessly) and 91-99 % of the skyline's
    // textured pixels; a layer labelled at random would hold ~30 % / ~70 %.
    EXPECT_GT(near_ok, 0.7) << "view " << i;
    EXPECT_GT(far_ok, 0.85) << "view " << i;
  }
}

// The motivating failure and its fix, on the fused view against the noise-free ghost-free truth.
TEST(FusionSimNear, OneHomographyBlursANearLayerAHomographyPerLayerDoesNot) {
  const sim::SimSequence& s = near_sequence();
  MultiviewFusionOptions o;
  o.registration.max_layers = ViewRegistrationOptions::kAutoLayers;
  auto per_layer = fuse_views(as_views(s), s.reference, o);
  ASSERT_TRUE(per_layer) << per_layer.error().describe();
  // The same lens model for one homography: the comparison is of the registration alone (fitted on a
  // ghost layer full of parallax residue, the model would be worse too).
  MultiviewFusionOptions single;
  single.lens = per_layer->lens;
  auto one = fuse_views(as_views(s), s.reference, single);
  ASSERT_TRUE(one) << one.error().describe();
  const sim::FusionScore a = sim::score_fusion(s, one->fused), b = sim::score_fusion(s, per_layer->fused);
  optics::SimWorld step = s.world;
  step.slider_mm = near_spec().slider_step_mm;
  std::printf(
      "near facades (%.0f m, %.0f mm steps: %.2f px parallax per view), V = %zu, lens %s: centre (%.1f, %.1f), %zu "
      "ratio(s)\n",
      s.world.layers[1].depth_m, step.slider_mm, -optics::parallax_px(step, s.world.layers[1].depth_m).x,
      s.views.size(), per_layer->lens_source.c_str(), per_layer->lens.centre.x, per_layer->lens.centre.y,
      per_layer->lens.ratios.size());
  std::printf("                 PSNR ghost before -> after   PSNR outside before -> after   residual   ms\n");
  std::printf("one homography   %8.2f -> %8.2f        %8.2f -> %8.2f          %+.3f   %.0f\n", a.psnr_ghost_before,
              a.psnr_ghost_after, a.psnr_outside_before, a.psnr_outside_after, a.residual_ghost_energy,
              one->elapsed_ms);
  std::printf("per layer        %8.2f -> %8.2f        %8.2f -> %8.2f          %+.3f   %.0f\n", b.psnr_ghost_before,
              b.psnr_ghost_after, b.psnr_outside_before, b.psnr_outside_after, b.residual_ghost_energy,
              per_layer->elapsed_ms);
  {
    // Where the error is: inside each layer, and the band along the facades' edges (occlusion).
    const auto& nl = s.world.layers[1];
    const cv::Size size = s.truth.size();
    cv::Mat near_in = nl.alpha(cv::Rect(nl.margin_px, 0, size.width, size.height)) > 0.5, far_in = ~near_in, band;
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(31, 31));
    cv::erode(near_in, near_in, k);
    cv::erode(far_in, far_in, k);
    band = ~(near_in | far_in) & s.scored_region;
    cv::Mat ghosts;
    cv::dilate(s.ghost_region, ghosts, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21)));
    auto psnr = [&](const cv::Mat& f, const cv::Mat& region) {
      cv::Mat d;
      cv::subtract(f, s.truth, d, cv::noArray(), CV_64F);
      d = d.mul(d);
      const cv::Mat r = region & ~ghosts;
      const double n = 3.0 * cv::countNonZero(r);
      const cv::Scalar sum = cv::sum(d.setTo(0, ~r));
      return 10 * std::log10(n / (sum[0] + sum[1] + sum[2]));
    };
    const cv::Mat& refv = s.views[static_cast<size_t>(s.reference)];
    std::printf("outside the ghosts, PSNR   reference   one homography   per layer\n");
    std::printf("  facades (15 px in)       %8.2f   %14.2f   %9.2f\n", psnr(refv, near_in), psnr(one->fused, near_in),
                psnr(per_layer->fused, near_in));
    std::printf("  skyline (15 px in)       %8.2f   %14.2f   %9.2f\n", psnr(refv, far_in), psnr(one->fused, far_in),
                psnr(per_layer->fused, far_in));
    std::printf("  30 px band on the edges  %8.2f   %14.2f   %9.2f\n", psnr(refv, band), psnr(one->fused, band),
                psnr(per_layer->fused, band));
  }
  for (size_t i = 0; i < s.views.size(); ++i) {
    EXPECT_EQ(one->views[i].registration.layer_count(), 1);
    if (static_cast<int>(i) != s.reference) {
      EXPECT_EQ(per_layer->views[i].registration.layer_count(), 2) << "view " << i;
    }
  }
  // One homography registers the dominant layer and blurs the other by the median of views 6.6 and
  // 13.2 px off: outside the ghosts the fused view is farther from the truth than the reference itself
  // (measured 50.9 -> 40.0 dB).
  EXPECT_LT(a.psnr_outside_after, a.psnr_outside_before - 1.0);
  // Per layer: measured 46.8 dB outside, +6.7 dB over one homography but still 4.2 dB below the
  // reference (each layer registered to 0.1-0.4 px, not a distant scene's 0.03: open, see
  // docs/reflective.md), so the bar here is the gain, not the distant scene's "reference - 0.5 dB":
  // +5 dB fails a labelling that leaves either layer blurred. The ghosts go: +9.0 dB measured, held
  // to FusionSim's noisy-view bar of +8.
  EXPECT_GT(b.psnr_outside_after, a.psnr_outside_after + 5.0);
  EXPECT_GE(b.psnr_ghost_after, b.psnr_ghost_before + 8);
  // The report names the layers.
  const auto j = to_json(*per_layer);
  EXPECT_EQ(j["max_layers"], ViewRegistrationOptions::kAutoLayers);
  EXPECT_EQ(j["views"][0]["layers"], 2);
  EXPECT_EQ(j["views"][0]["layer_fits"].size(), 2u);
  EXPECT_EQ(j["views"][static_cast<size_t>(s.reference)]["layers"], 1);
}

}  // namespace
}  // namespace flarerig
