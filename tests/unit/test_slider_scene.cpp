// The sim's 3D slider scene (issue #15 part 3): parallax by depth, and the Fig. 7b effect measured on
// rendered views — each ghost moves by -k times its source's displacement, against the scene.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "mocks/sim/multiview_ghosts.h"
#include "daemon/optics/renderer.h"
#include "daemon/optics/slider_scene.h"

namespace flarerig {
namespace {

// A delta PSF: the rendered image is the scene radiance itself, so positions are measured exactly.
optics::PsfSet delta_psf() {
  optics::PsfSet p;
  for (auto& b : p.band) {
    b = cv::Mat(15, 15, CV_32F, cv::Scalar(0));
    b.at<float>(7, 7) = 1;
  }
  return p;
}

cv::Mat luminance(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return g;
}

// Intensity-weighted centroids of the connected blobs of a ghost-only image.
std::vector<cv::Point2d> blob_centroids(const cv::Mat& ghosts) {
  double peak = 0;
  cv::minMaxLoc(ghosts, nullptr, &peak);
  cv::Mat mask = ghosts > 1e-3 * peak, labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<cv::Point3d> acc(static_cast<size_t>(n));
  for (int y = 0; y < ghosts.rows; ++y)
    for (int x = 0; x < ghosts.cols; ++x) {
      const int l = labels.at<int>(y, x);
      if (l == 0) continue;
      const double v = ghosts.at<float>(y, x);
      acc[static_cast<size_t>(l)] += cv::Point3d(v * x, v * y, v);
    }
  std::vector<cv::Point2d> out;
  for (int l = 1; l < n; ++l)
    out.push_back({acc[static_cast<size_t>(l)].x / acc[static_cast<size_t>(l)].z,
                   acc[static_cast<size_t>(l)].y / acc[static_cast<size_t>(l)].z});
  return out;
}

cv::Point2d source_centroid(const cv::Mat& lum, cv::Point2d near) {
  const cv::Rect win = cv::Rect(static_cast<int>(near.x) - 12, static_cast<int>(near.y) - 12, 25, 25) &
                       cv::Rect(0, 0, lum.cols, lum.rows);
  double peak = 0;
  cv::Point at;
  cv::minMaxLoc(lum(win), nullptr, &peak, nullptr, &at);
  const cv::Rect core = cv::Rect(win.x + at.x - 5, win.y + at.y - 5, 11, 11) & cv::Rect(0, 0, lum.cols, lum.rows);
  double bg = 0;  // the scene under the lamp is ~1e-5 of its peak: its texture does not move the centroid
  cv::minMaxLoc(lum(win), &bg);
  cv::Point3d acc;
  for (int y = core.y; y < core.y + core.height; ++y)
    for (int x = core.x; x < core.x + core.width; ++x) {
      const double v = std::max(0.0, lum.at<float>(y, x) - bg);
      acc += cv::Point3d(v * x, v * y, v);
    }
  return {acc.x / acc.z, acc.y / acc.z};
}

// b(x) = a(x - d) over `region`: phase correlation, then Gauss-Newton on the band-limited images (phase
// correlation's sub-pixel peak is biased towards whole pixels, by 0.3 px at a 0.4 px shift).
double layer_shift_x(const cv::Mat& a, const cv::Mat& b, cv::Rect region) {
  cv::Mat window;
  cv::createHanningWindow(window, region.size(), CV_32F);
  double d = cv::phaseCorrelate(a(region), b(region), window).x;
  cv::Mat ax;
  cv::Sobel(a, ax, CV_32F, 1, 0, 1, 0.5);  // central difference
  for (int iteration = 0; iteration < 5; ++iteration) {
    const cv::Mat back = optics::translate_band_limited(b, -d, 0);  // = a(x - e), e = the remaining shift
    const cv::Mat diff = back(region) - a(region);
    d -= cv::sum(diff.mul(ax(region)))[0] / cv::sum(ax(region).mul(ax(region)))[0];
  }
  return d;
}

TEST(MultiviewSliderScene, DefaultWorldHasNoParallax) {
  optics::SimWorld world = optics::make_night_scene({});
  world.slider_mm = 250;  // no layers, no focal length: the slider changes nothing
  const optics::PsfSet psf = delta_psf();
  optics::SimWorld at_zero = world;
  at_zero.slider_mm = 0;
  EXPECT_EQ(cv::norm(optics::render_splat(world, psf, {}), optics::render_splat(at_zero, psf, {}), cv::NORM_INF), 0.0);
  EXPECT_EQ(optics::parallax_px(world, 10).x, 0.0);
}

TEST(MultiviewSliderScene, CompositeAtZeroIsTheBackground) {
  const optics::SimWorld world = optics::make_slider_scene({cv::Size(512, 342), 3});
  ASSERT_EQ(world.layers.size(), 2u);
  EXPECT_LT(cv::norm(optics::composite_layers(world), world.background, cv::NORM_INF), 1e-6);
}

// Fig. 7b: per view, the near layer moves by f t / Z_near, the skyline by f t / Z_far (much less); a
// source moves with its layer and each of its ghosts by -k times that, i.e. against the scene.
TEST(MultiviewSliderScene, GhostsMoveAgainstTheSceneByMinusK) {
  optics::SceneOptions so{cv::Size(768, 512), 5};
  so.light_sources = 8;
  optics::SimWorld world = optics::make_slider_scene(so, {300, 6, 2, 400});
  world.ghost_centre_offset = {14, -9};
  ASSERT_GE(world.sources.size(), 3u);
  const optics::PsfSet psf = delta_psf();
  const double step_mm = 40;
  const int views = 5;
  const cv::Rect near_region(static_cast<int>(0.02 * so.size.width), static_cast<int>(0.5 * so.size.height),
                             static_cast<int>(0.2 * so.size.width), static_cast<int>(0.3 * so.size.height));
  // The skyline's facades (windows, texture) in the gap between the near ones; the sky above has too
  // little texture for a tenth of a pixel.
  const cv::Rect far_region(static_cast<int>(0.36 * so.size.width), static_cast<int>(0.45 * so.size.height),
                            static_cast<int>(0.28 * so.size.width), static_cast<int>(0.36 * so.size.height));
  // One far source (the one farthest from the centre: its ghosts are clear of it and of each other) and
  // one near lamp, each rendered alone so its ghosts are not confused with another's.
  size_t far_source = 0;
  for (size_t i = 0; i < world.sources.size(); ++i)
    if (world.sources[i].depth_m > 100 &&
        cv::norm(cv::Point2d(world.sources[i].x, world.sources[i].y) - world.centre()) >
            cv::norm(cv::Point2d(world.sources[far_source].x, world.sources[far_source].y) - world.centre()))
      far_source = i;
  ASSERT_GT(world.sources[far_source].depth_m, 100);
  ASSERT_LT(world.sources.back().depth_m, 10);
  const size_t chosen[] = {far_source, world.sources.size() - 1};
  int ghosts_measured = 0;
  std::vector<cv::Mat> scene_views;
  std::printf("view  slider_mm  near_dx  far_dx  | source  k      source_dx  ghost_dx  -k*source_dx\n");
  for (size_t which : chosen) {
    optics::SimWorld one = world;
    one.sources = {world.sources[which]};
    optics::SimWorld no_ghosts = one;
    no_ghosts.ghosts.clear();
    cv::Point2d s0;
    std::vector<cv::Point2d> g0;
    for (int v = 0; v < views; ++v) {
      one.slider_mm = no_ghosts.slider_mm = v * step_mm;
      const cv::Mat plain = luminance(optics::render_splat(no_ghosts, psf, {}));
      const cv::Mat ghosts = luminance(optics::render_splat(one, psf, {})) - plain;
      if (which == chosen[0]) scene_views.push_back(plain);
      const auto truth = sim::ghost_truth(one);  // identifies which measured blob is which ghost
      const cv::Point2d s =
          source_centroid(plain, truth.empty() ? cv::Point2d{}
                                               : cv::Point2d{one.sources[0].x, one.sources[0].y} +
                                                     optics::parallax_px(one, one.sources[0].depth_m));
      const auto blobs = blob_centroids(ghosts);
      std::vector<cv::Point2d> g;
      for (const auto& t : truth) {
        cv::Point2d best{1e9, 1e9};
        for (const auto& b : blobs)
          if (cv::norm(b - t.at) < cv::norm(best - t.at)) best = b;
        g.push_back(best);
      }
      if (v == 0) {
        s0 = s, g0 = g;
        continue;
      }
      const cv::Point2d ds = s - s0;
      const double expected_ds = -world.focal_px * one.slider_mm / 1000.0 / one.sources[0].depth_m;
      EXPECT_NEAR(ds.x, expected_ds, 0.05) << "source " << which << " view " << v;
      EXPECT_NEAR(ds.y, 0, 0.05);
      for (size_t j = 0; j < truth.size(); ++j) {
        const auto& spec = one.ghosts[static_cast<size_t>(truth[j].spec)];
        if (!truth[j].visible || !sim::ghost_truth({s0}, one.ghosts, one.ghost_centre(), so.size)[j].visible)
          continue;  // cut by the border, on the source
        ++ghosts_measured;
        const cv::Point2d dg = g[j] - g0[j];
        std::printf("%4d  %9.0f  %7s  %6s  | %6zu  %5.2f  %9.3f  %8.3f  %12.3f\n", v, one.slider_mm, "", "", which,
                    spec.k, ds.x, dg.x, -spec.k * ds.x);
        EXPECT_NEAR(dg.x, -spec.k * ds.x, 0.05 + 0.01 * std::abs(ds.x))
            << "source " << which << " ghost k " << spec.k << " view " << v;
        EXPECT_NEAR(dg.y, -spec.k * ds.y, 0.05);
      }
    }
  }
  EXPECT_GE(ghosts_measured, 3 * (views - 1)) << "ghosts of both sources were measured in every view";
  // The scene itself: the near facades move far more than the skyline, both by f t / Z.
  for (int v = 1; v < views; ++v) {
    const double t_m = v * step_mm / 1000.0;
    const double near_dx = layer_shift_x(scene_views[0], scene_views[static_cast<size_t>(v)], near_region);
    const double far_dx = layer_shift_x(scene_views[0], scene_views[static_cast<size_t>(v)], far_region);
    std::printf("%4d  %9.0f  %7.3f  %6.3f\n", v, v * step_mm, near_dx, far_dx);
    EXPECT_NEAR(near_dx, -world.focal_px * t_m / 6.0, 0.02);
    EXPECT_NEAR(far_dx, -world.focal_px * t_m / 300.0, 0.02);
    EXPECT_GT(std::abs(near_dx), 10 * std::abs(far_dx));
  }
}

}  // namespace
}  // namespace flarerig
