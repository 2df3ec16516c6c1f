// The independent frame generator (tests/support/independent_frames.h): the physical properties the
// static-check and ghost benches rely on. Small frames keep the suite fast.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "tests/support/independent_frames.h"

namespace fi = flarerig::independent;

namespace {

fi::NightPairSpec small_spec(uint64_t seed) {
  fi::NightPairSpec s;
  s.width = 384, s.height = 256, s.seed = seed;
  return s;
}

cv::Mat luminance(const cv::Mat& rgb) {
  cv::Mat y;
  cv::transform(rgb, y, cv::Matx13f(0.2126f, 0.7152f, 0.0722f));
  return y;
}

// Intensity centroid of the luminance in r minus the mean of r's border (the facade around a window); linear
// (no clamping), so a smooth background moving with the window adds the same moment to both frames.
cv::Point2d centroid(const cv::Mat& rgb, cv::Rect r) {
  cv::Mat y = luminance(rgb(r));
  double border = 0;
  int n = 0;
  for (int i = 0; i < y.rows; ++i)
    for (int j = 0; j < y.cols; ++j)
      if (i == 0 || j == 0 || i == y.rows - 1 || j == y.cols - 1) border += y.at<float>(i, j), ++n;
  border /= n;
  double sw = 0, sx = 0, sy = 0;
  for (int i = 0; i < y.rows; ++i)
    for (int j = 0; j < y.cols; ++j) {
      double w = y.at<float>(i, j) - border;
      sw += w, sx += w * (r.x + j), sy += w * (r.y + i);
    }
  return {sx / sw, sy / sw};
}

}  // namespace

TEST(IndependentFrames, ZeroShiftPairHasIdenticalSceneBesidesTheFlare) {
  const fi::NightPair p = fi::make_night_pair(small_spec(11));
  ASSERT_EQ(p.gt_clean.type(), CV_32FC3);
  ASSERT_EQ(p.gt.size(), cv::Size(384, 256));
  const cv::Mat scene = p.flare_clean - p.flare_layer;
  double worst = 0;
  int compared = 0;
  for (int y = 0; y < scene.rows; ++y)
    for (int x = 0; x < scene.cols; ++x) {
      const auto f = p.flare_clean.at<cv::Vec3f>(y, x), g = p.gt_clean.at<cv::Vec3f>(y, x),
                 d = scene.at<cv::Vec3f>(y, x);
      if (std::max({f[0], f[1], f[2], g[0], g[1], g[2]}) >= 0.9999f) continue;
      for (int c = 0; c < 3; ++c) worst = std::max(worst, double(std::abs(d[c] - g[c])));
      ++compared;
    }
  EXPECT_GT(compared, scene.rows * scene.cols * 9 / 10);
  EXPECT_LT(worst, 1e-5);
  // the flare is real light: much more of it 10-60 px from the sources than outside the mask
  cv::Mat ring = cv::Mat::zeros(p.source_mask.size(), CV_8U);
  for (cv::Point2d src : p.sources) cv::circle(ring, cv::Point(int(src.x), int(src.y)), 60, 255, -1);
  for (cv::Point2d src : p.sources) cv::circle(ring, cv::Point(int(src.x), int(src.y)), 10, 0, -1);
  const double near = cv::mean(p.flare_layer, ring)[1], far = cv::mean(p.flare_layer, ~p.source_mask)[1];
  EXPECT_GT(near, 5 * far);
  EXPECT_GT(cv::mean(p.flare_layer, ~p.source_mask)[1], 0.0);
  EXPECT_EQ(p.sources.size(), 3u);
  EXPECT_NEAR(p.gain_e_per_dn, 12000, 1e-9);
}

TEST(IndependentFrames, HalfPixelShiftMovesLitWindowsByHalfAPixel) {
  fi::NightPairSpec s = small_spec(12);
  s.width = 512, s.height = 342, s.shift_x = 0.5;
  const fi::NightPair p = fi::make_night_pair(s);
  const cv::Mat moved = p.flare_clean - p.flare_layer;  // the flare frame's scene alone
  int checked = 0;
  for (const cv::Rect2d& w : p.windows) {
    cv::Rect r(int(std::floor(w.x)) - 3, int(std::floor(w.y)) - 3, int(std::ceil(w.width)) + 7,
               int(std::ceil(w.height)) + 7);
    if (w.width < 3 || (r & cv::Rect(0, 0, s.width, s.height)) != r) continue;
    bool near_source = false;
    for (const cv::Rect2d& o : p.windows)  // alone in r, blur tails included
      near_source |= &o != &w && (cv::Rect2d(o.x - 3, o.y - 3, o.width + 6, o.height + 6) & cv::Rect2d(r)).area() > 0;
    for (cv::Point2d src : p.sources)
      near_source |= std::hypot(src.x - (w.x + w.width / 2), src.y - (w.y + w.height / 2)) < 80;
    double top = 0;
    cv::minMaxLoc(p.flare_clean(r).reshape(1), nullptr, &top);
    if (near_source || top >= 0.999) continue;
    const cv::Point2d a = centroid(p.gt_clean, r), b = centroid(moved, r);
    EXPECT_NEAR(b.x - a.x, 0.5, 0.02) << "window at " << w;
    EXPECT_NEAR(b.y - a.y, 0.0, 0.02) << "window at " << w;
    ++checked;
  }
  EXPECT_GE(checked, 8);  // isolated windows (nothing else lit within 3 px), away from the sources
}

TEST(IndependentFrames, ShotNoiseVarianceIsMeanTimesGain) {
  fi::SensorModel sensor;
  const double fw = sensor.full_well_e;
  for (double electrons : {2.0, 25.0, 600.0, 6000.0}) {  // both Poisson branches, from read- to shot-limited
    const cv::Mat flat(256, 256, CV_32FC3, cv::Scalar::all(electrons / fw));
    const cv::Mat noisy = fi::expose(flat, sensor, 5, 6);
    cv::Scalar mean, sd;
    cv::meanStdDev(noisy.reshape(1), mean, sd);
    const double var_e = sd[0] * sd[0] * fw * fw, step = fw / (16383 - sensor.black_level_dn);
    const double expected = electrons + sensor.read_noise_e * sensor.read_noise_e +
                            sensor.row_noise_e * sensor.row_noise_e + step * step / 12 +
                            std::pow(sensor.prnu * electrons, 2);
    EXPECT_NEAR(var_e / expected, 1.0, 0.05) << electrons << " e-";
    EXPECT_NEAR(mean[0] * fw, electrons, 0.02 * electrons + 0.05) << electrons << " e-";
    const cv::Mat var = fi::noise_variance(flat, sensor);
    EXPECT_NEAR(var.at<cv::Vec3d>(0, 0)[0] * fw * fw, electrons + 9 + step * step / 12, 1e-4 * electrons);
  }
  // a full well reads exactly white
  const cv::Mat bright(8, 8, CV_32FC3, cv::Scalar::all(3.0));
  EXPECT_EQ(cv::countNonZero(fi::expose(bright, sensor, 1, 1).reshape(1) != 1.0f), 0);
}

TEST(IndependentFrames, CramerRaoBoundShrinksAsOneOverRootLight) {
  double crb[3];
  const double light[3] = {1.0, 0.25, 1.0 / 16};
  for (int i = 0; i < 3; ++i) {
    fi::NightPairSpec s = small_spec(13);
    s.light_scale = light[i];
    crb[i] = fi::oracle_crb_px(fi::make_night_pair(s));
    ASSERT_TRUE(std::isfinite(crb[i]));
  }
  EXPECT_GT(crb[0], 1e-5);
  EXPECT_LT(crb[0], 0.05);
  EXPECT_NEAR(crb[1] / crb[0], 2.0, 0.25);  // shot-noise limited: x4 light, /2 bound
  EXPECT_GT(crb[2] / crb[1], 1.9);          // darker: read noise starts to matter too
  EXPECT_LT(crb[2] / crb[1], 2.8);
}

TEST(IndependentFrames, GhostsLieOnTheLineThroughSourceAndCentre) {
  fi::GhostFrameSpec s;
  s.width = 512, s.height = 342, s.seed = 21;
  s.centre = {270, 160};  // decentred by ~15 px
  s.sources = {{120, 90}, {420, 70}, {380, 260}};
  s.ratios = {0.35, 0.8, -0.45, 1.3};
  s.ghost_level = 0.03, s.noise_scale = 0, s.scatter = 0;
  const fi::GhostFrame f = fi::make_ghost_frame(s);
  ASSERT_FALSE(f.gt.empty());
  ASSERT_GT(f.ghosts.size(), 6u);
  EXPECT_FALSE(f.windows.empty());
  const cv::Mat diff = luminance(f.flare_clean - f.gt_clean);
  int measured = 0;
  for (const auto& g : f.ghosts) {
    const cv::Point2d sc = f.sources[g.source] - f.centre, gc = g.pos - f.centre;
    EXPECT_NEAR((sc.x * gc.y - sc.y * gc.x) / std::hypot(sc.x, sc.y), 0.0, 1e-9);  // on the line
    EXPECT_NEAR(gc.x, -g.k * sc.x, 1e-9);
    EXPECT_NEAR(gc.y, -g.k * sc.y, 1e-9);
    // the rendered light of the ghost is centred there (isolated, fully on-frame ghosts)
    const double ext = g.radius * 1.05 + 6;
    bool isolated = g.pos.x > ext && g.pos.y > ext && g.pos.x < s.width - 1 - ext && g.pos.y < s.height - 1 - ext;
    for (const auto& o : f.ghosts)
      if (&o != &g) isolated &= cv::norm(o.pos - g.pos) > ext + o.radius * 1.05 + 6;
    for (cv::Point2d src : f.sources) isolated &= cv::norm(src - g.pos) > ext + 8;
    if (!isolated) continue;
    double sw = 0, sx = 0, sy = 0;
    for (int y = int(g.pos.y - ext); y <= int(g.pos.y + ext) + 1; ++y)
      for (int x = int(g.pos.x - ext); x <= int(g.pos.x + ext) + 1; ++x) {
        const double w = diff.at<float>(y, x);
        sw += w, sx += w * x, sy += w * y;
      }
    EXPECT_NEAR(sx / sw, g.pos.x, 0.1);
    EXPECT_NEAR(sy / sw, g.pos.y, 0.1);
    ++measured;
  }
  EXPECT_GT(measured, 2);
  for (const auto& a : f.ghosts)
    for (const auto& b : f.ghosts)
      if (std::abs(a.k) < std::abs(b.k)) {
        EXPECT_LT(a.radius, b.radius);
      }
  const fi::GhostFrameSpec c = fi::collinear_sources_spec(4, 1.5);
  ASSERT_EQ(c.sources.size(), 2u);
  const cv::Point2d u = c.sources[0] - c.centre, v = c.sources[1] - c.centre;
  EXPECT_NEAR(std::abs(std::atan2(u.x * v.y - u.y * v.x, u.dot(v))) * 180 / CV_PI, 1.5, 1e-9);
}

TEST(IndependentFrames, DeterministicBySeedAndMovingObjectCoversFivePercent) {
  fi::NightPairSpec s = small_spec(31);
  s.width = 256, s.height = 171, s.moving_object = true, s.shift_y = -0.3, s.rotation_deg = 0.1;
  const fi::NightPair a = fi::make_night_pair(s), b = fi::make_night_pair(s);
  EXPECT_EQ(cv::norm(a.gt, b.gt, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.flare, b.flare, cv::NORM_INF), 0.0);
  s.seed = 32;
  const fi::NightPair c = fi::make_night_pair(s);
  EXPECT_GT(cv::norm(a.gt, c.gt, cv::NORM_INF), 0.01);
  EXPECT_GT(cv::norm(a.gt, a.flare, cv::NORM_L1) / double(a.gt.total()), 1e-5);  // independent noise in the two frames
  const double area = double(a.moving_object.area()) / (s.width * s.height);
  EXPECT_GT(area, 0.04);
  EXPECT_LT(area, 0.07);
  EXPECT_TRUE(std::isfinite(fi::oracle_crb_px(a)));
  fi::GhostFrameSpec g;
  g.width = 320, g.height = 214, g.seed = 5, g.centre = {160, 107}, g.sources = {{60, 50}};
  EXPECT_EQ(cv::norm(fi::make_ghost_frame(g).flare, fi::make_ghost_frame(g).flare, cv::NORM_INF), 0.0);
}
