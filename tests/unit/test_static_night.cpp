// The static check at night (#26), on frames it did not make (the independent generator of tests/support/)
// and on the sim: sigma covers the error, the darkest frames say undetermined with the right advice
// (never "moved" by tens of pixels), and a still camera is never prompted for want of precision.
#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/noise_model.h"
#include "daemon/analysis/static_check.h"
#include "daemon/optics/lens_state.h"
#include "mocks/sim/sim_camera.h"
#include "mocks/sim/sim_pair.h"
#include "tests/support/independent_frames.h"

namespace flarerig {
namespace {

struct Checked {
  StaticCheckResult r;
  double ex, ey, oracle;
};

// The check on an independent pair (its frames are RGB; the check reads OpenCV's BGR).
Result<StaticCheckResult> check_pair(const independent::NightPair& p) {
  cv::Mat gt, fl;
  cv::cvtColor(p.gt, gt, cv::COLOR_RGB2BGR);
  cv::cvtColor(p.flare, fl, cv::COLOR_RGB2BGR);
  return check_static(gt, fl);
}

Checked check_independent(double light, double read_noise, double dx, double dy, std::uint64_t seed) {
  independent::NightPairSpec s;
  s.seed = seed;
  s.light_scale = light;
  s.read_noise_scale = read_noise;
  s.shift_x = dx;
  s.shift_y = dy;
  const independent::NightPair p = independent::make_night_pair(s);
  auto r = check_pair(p);
  EXPECT_TRUE(r) << r.error().message;
  if (!r) return {};
  return {*r, r->dx - dx, r->dy - dy, independent::oracle_crb_px(p)};
}

TEST(SensorNoise, FitsShotAndReadNoiseOfAFrame) {
  // Poisson-like noise at 200 e- per white on a ramp from 1 % to 80 % of white with a little texture: the
  // fit finds gain 1/200 and read 9/200^2.
  cv::Mat clean(400, 400, CV_32F), texture(400, 400, CV_32F), noisy(400, 400, CV_32F);
  cv::RNG rng(5);
  rng.fill(texture, cv::RNG::UNIFORM, -0.01, 0.01);
  cv::GaussianBlur(texture, texture, cv::Size(), 4);
  for (int y = 0; y < clean.rows; ++y)
    for (int x = 0; x < clean.cols; ++x)
      clean.at<float>(y, x) = 0.01f + 0.79f * x / clean.cols + texture.at<float>(y, x);
  for (int y = 0; y < clean.rows; ++y)
    for (int x = 0; x < clean.cols; ++x) {
      const double e = clean.at<float>(y, x) * 200.0;
      noisy.at<float>(y, x) = static_cast<float>((e + rng.gaussian(std::sqrt(e + 9.0))) / 200.0);
    }
  const SensorNoise n = estimate_sensor_noise(noisy);
  ASSERT_TRUE(n.measured);
  EXPECT_NEAR(n.gain, 1.0 / 200, 0.15 / 200);
  EXPECT_NEAR(n.variance(0.3), 9.0 / 40000 + 0.3 / 200, 0.15 * (9.0 / 40000 + 0.3 / 200));
}

// Fixed seeds over the light sweep (a normal night down to 1/16 with 5x the read noise): errors inside
// 1 and 2 sigma at least as often as a Gaussian would have them (the bench has the per-level table), the
// reported bound never above the error it is a bound of by much, and every still pair called static.
TEST(StaticNight, SigmaCoversTheErrorAcrossTheLightSweepOnIndependentFrames) {
  int axes = 0, in1 = 0, in2 = 0;
  const double levels[][2] = {{1.0, 1.0}, {0.25, 2.0}, {0.0625, 5.0}};
  for (const auto& l : levels)
    for (std::uint64_t seed : {501, 502})
      for (const auto& t : {cv::Point2d(0, 0), cv::Point2d(0.21, -0.12), cv::Point2d(-0.35, 0.35)}) {
        const Checked c = check_independent(l[0], l[1], t.x, t.y, seed);
        const std::string what = "light " + std::to_string(l[0]) + " seed " + std::to_string(seed) + " truth (" +
                                 std::to_string(t.x) + ", " + std::to_string(t.y) +
                                 "): " + to_string(c.r.motion_verdict) + " " + c.r.reason;
        ASSERT_TRUE(std::isfinite(c.r.sigma_px)) << what;
        EXPECT_GT(c.r.crb_px, 0) << what;
        EXPECT_LE(c.r.crb_px, c.r.sigma_px) << "sigma is never below the bound: " << what;
        EXPECT_LT(std::hypot(c.ex, c.ey), 0.05) << what;
        for (double e : {c.ex, c.ey}) {
          ++axes;
          in1 += std::abs(e) <= c.r.sigma_px;
          in2 += std::abs(e) <= 2 * c.r.sigma_px;
        }
        if (t.x == 0 && t.y == 0) EXPECT_EQ(c.r.motion_verdict, StaticVerdict::Static) << what;
        if (std::hypot(t.x, t.y) > 0.45) EXPECT_EQ(c.r.motion_verdict, StaticVerdict::Moved) << what;
      }
  EXPECT_GE(in1, axes * 68 / 100) << in1 << " of " << axes << " axis errors inside 1 sigma";
  EXPECT_GE(in2, axes * 95 / 100) << in2 << " of " << axes << " axis errors inside 2 sigma";
}

TEST(StaticNight, TheBoundIsTheFramesOwnAndFollowsTheLight) {
  // The check's crb_px comes from its own noise model, the noisy GT's gradient with its noise energy taken
  // out, over the pixels it used; the generator's from the noiseless scene's exact gradient over all
  // unmasked pixels. The check's is larger (fewer pixels; a finite-difference gradient under-reads the
  // sharpest window edges: measured 2-6x, bench/RESULTS.md) and never below the oracle; both grow as the
  // light falls.
  const Checked bright = check_independent(1.0, 1.0, 0.1, 0.05, 503),
                dark = check_independent(0.0625, 5.0, 0.1, 0.05, 503);
  for (const Checked* c : {&bright, &dark}) {
    EXPECT_GT(c->r.crb_px, c->oracle);
    EXPECT_LT(c->r.crb_px, 10 * c->oracle);
  }
  EXPECT_GT(dark.r.crb_px, 1.5 * bright.r.crb_px);
  EXPECT_GT(dark.oracle, 1.5 * bright.oracle);
}

TEST(StaticNight, TheDarkestFramesSayUndeterminedNeverMoved) {
  // Far below the sweep: 1/512 of a normal night with 10x the read noise (the windows hold a few photons,
  // the rest is read noise). Truly still: the answer may be static or undetermined, never "moved" with a
  // shift of pixels locked onto noise.
  for (std::uint64_t seed : {504, 505}) {
    const Checked c = check_independent(1.0 / 512, 10.0, 0, 0, seed);
    EXPECT_NE(c.r.motion_verdict, StaticVerdict::Moved) << c.r.reason;
    EXPECT_LT(std::hypot(c.ex, c.ey), 1.0) << "a shift locked onto noise: " << c.r.reason;
    if (c.r.verdict == StaticVerdict::Undetermined)
      EXPECT_NE(c.r.advice.find("longer exposure"), std::string::npos) << c.r.advice;
  }
  // The sim's few-photon frame: ~5 e- on the facades, ~1 e- sky, the frame clipped at black.
  sim::SimPairSpec s;
  s.brightness = 0.004;
  s.seed = 31;
  const auto p = sim::render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_NE(r->motion_verdict, StaticVerdict::Moved) << r->reason;
  if (r->verdict == StaticVerdict::Undetermined)
    EXPECT_NE(r->advice.find("longer exposure"), std::string::npos) << r->advice;
}

TEST(StaticNight, FlareOverMostOfTheFrameIsNeverASureVerdictOfNoise) {
  // Independent frames with 8x the scattering flare: whatever is left must not produce a wrong sure answer.
  independent::NightPairSpec s;
  s.seed = 506;
  s.sources = 8;
  s.flare_strength = 8;
  s.light_scale = 0.25;
  auto r = check_pair(independent::make_night_pair(s));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_NE(r->motion_verdict, StaticVerdict::Moved) << r->reason;
  if (std::isfinite(r->sigma_px)) EXPECT_LT(std::hypot(r->dx, r->dy), 3 * r->sigma_px + 0.02) << r->reason;
}

TEST(StaticNight, AStillSimCameraIsNeverPromptedInAHundredFlareShots) {
  // The sim rig at its defaults (1024x683, ISO 400, 1/4 s): a GT through the clean lens, then 100 flare
  // shots through oil of an unmoving camera. Every one must be static: an undetermined shot is a prompt.
  auto world = std::make_shared<optics::SimWorld>(optics::make_night_scene({}));
  world->lens = *optics::lens_preset("clean", 1);
  sim::SimCamera cam(world, {});
  ASSERT_TRUE(cam.open());
  const auto dir = std::filesystem::temp_directory_path() / ("flarerig-night-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto gt = cam.capture(dir / "gt.png");
  ASSERT_TRUE(gt) << gt.error().message;
  world->lens = *optics::lens_preset("oil", 2);
  int prompts = 0;
  std::string first;
  for (int i = 0; i < 100; ++i) {
    auto fl = cam.capture(dir / "flare.png");
    ASSERT_TRUE(fl) << fl.error().message;
    auto r = check_static(gt->linear, fl->linear);
    ASSERT_TRUE(r) << r.error().message;
    if (r->verdict != StaticVerdict::Static) {
      ++prompts;
      if (first.empty()) first = "shot " + std::to_string(i + 1) + ": " + to_string(r->verdict) + " " + r->reason;
    }
  }
  std::filesystem::remove_all(dir);
  EXPECT_EQ(prompts, 0) << first;
}

}  // namespace
}  // namespace flarerig
