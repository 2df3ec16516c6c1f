// Static check on the hard cases of DESIGN.md, each with an asserted error bound.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/analysis/static_check.h"
#include "daemon/analysis/subpixel_shift.h"
#include "mocks/sim/sim_pair.h"

namespace flarerig {
namespace {

using sim::render_pair;
using sim::SimPairSpec;

double shift_error(const StaticCheckResult& r, const optics::Pose& p) { return std::hypot(r.dx - p.dx, r.dy - p.dy); }

TEST(SubpixelShift, RecoversAnExactFourierShiftOfNoise) {
  // Pure estimator test: b is a shifted exactly (band-limited Fourier shift), no sim involved.
  cv::Mat a(128, 128, CV_32F);
  cv::randn(a, 0, 1);
  cv::GaussianBlur(a, a, cv::Size(), 1.5);
  cv::Mat spec, b;
  cv::dft(a, spec, cv::DFT_COMPLEX_OUTPUT);
  const double dx = 0.37, dy = -1.21;
  for (int v = 0; v < 128; ++v)
    for (int u = 0; u < 128; ++u) {
      double ku = u < 64 ? u : u - 128, kv = v < 64 ? v : v - 128;
      double ph = -2 * CV_PI * (ku * dx + kv * dy) / 128;
      cv::Vec2f& c = spec.at<cv::Vec2f>(v, u);
      c = cv::Vec2f(static_cast<float>(c[0] * std::cos(ph) - c[1] * std::sin(ph)),
                    static_cast<float>(c[0] * std::sin(ph) + c[1] * std::cos(ph)));
    }
  cv::dft(spec, b, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  const double noise = 1e-3;
  auto sa = structure_image(a, {}, 0.0, noise), sb = structure_image(b, {}, 0.0, noise);
  auto e = estimate_shift(sa, sb, 100, 8);
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.dx, dx, 0.01);
  EXPECT_NEAR(e.dy, dy, 0.01);
  EXPECT_GT(e.peak, 0.5);
}

TEST(StaticCheck, IdenticalSceneUnderHeavyFlareIsStatic) {
  SimPairSpec s;
  s.flare_lens = "heavy";
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_LT(shift_error(*r, {}), 0.05);
  EXPECT_LT(std::abs(r->rotation_deg), 0.01);
  EXPECT_FALSE(r->scene_change);
  EXPECT_TRUE(r->is_static) << r->reason;
}

struct ShiftCase {
  double dx, dy, rot, bound;
  const char* lens;
};
class StaticCheckShift : public ::testing::TestWithParam<ShiftCase> {};

TEST_P(StaticCheckShift, MeasuresCameraMotionUnderFlare) {
  const ShiftCase c = GetParam();
  SimPairSpec s;
  s.flare_lens = c.lens;
  s.pose = {c.dx, c.dy, c.rot};
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_LT(shift_error(*r, s.pose), c.bound) << "dx " << r->dx << " dy " << r->dy;
  // At 512 px a 0.015 deg rotation moves the frame corner by 0.07 px: the rotation resolution of the frame.
  EXPECT_NEAR(r->rotation_deg, c.rot, 0.015);
  const bool moved = std::hypot(c.dx, c.dy) > 0.25 || std::abs(c.rot) > 0.01;
  EXPECT_EQ(r->is_static, !moved) << r->reason;
}

INSTANTIATE_TEST_SUITE_P(HardCases, StaticCheckShift,
                         ::testing::Values(ShiftCase{0.05, 0.0, 0, 0.03, "oil"}, ShiftCase{0.3, -0.1, 0, 0.04, "oil"},
                                           ShiftCase{30.0, -12.0, 0, 0.05, "oil"},
                                           ShiftCase{0.0, 0.0, 0.1, 0.1, "dust"},
                                           ShiftCase{-0.2, 0.25, 0, 0.05, "fingerprint"},
                                           ShiftCase{0.05, 0.05, 0, 0.08, "heavy"}));

TEST(StaticCheck, NightFrameWithSnrBelowFive) {
  SimPairSpec s;
  s.brightness = 0.03;  // background ~ 40 e-: SNR < 5 on the facades
  s.pose = {0.3, 0.0, 0};
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_LT(shift_error(*r, s.pose), 0.1);
  EXPECT_FALSE(r->is_static);
}

TEST(StaticCheck, VeilingGlareThatHalvesContrastIsNotMotion) {
  SimPairSpec s;
  s.veiling_glare = 1.0;  // adds the mean level again: contrast halves
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_LT(shift_error(*r, {}), 0.05);
  EXPECT_FALSE(r->scene_change);
  EXPECT_TRUE(r->is_static) << r->reason;
}

TEST(StaticCheck, RepetitiveTextureDoesNotAlias) {
  SimPairSpec s;
  s.pose = {7.0, 0.0, 0};  // shift not a multiple of any window pitch
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_LT(shift_error(*r, s.pose), 0.05);
}

TEST(StaticCheck, MovingObjectIsASceneChange) {
  SimPairSpec s;
  s.moving_object = true;
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->scene_change);
  EXPECT_FALSE(r->is_static);
  EXPECT_FALSE(r->changed_regions.empty());
  EXPECT_LT(shift_error(*r, {}), 0.1) << "the object must not pull the motion estimate";
}

TEST(StaticCheck, SettingsChangeIsReported) {
  auto p = render_pair({});
  ExposureSettings a{400, 0.25, 8, 35, "daylight"}, b = a;
  b.iso = 800;
  auto r = check_static(p.gt, p.flare, {}, &a, &b);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->settings_match);
  EXPECT_FALSE(r->is_static);
  EXPECT_NE(r->reason.find("ISO 400 -> 800"), std::string::npos);
}

TEST(StaticCheck, BadInputIsAnErrorNotAVerdict) {
  cv::Mat a(256, 256, CV_32FC3, cv::Scalar::all(0)), b(256, 200, CV_32FC3, cv::Scalar::all(0.1));
  auto mismatch = check_static(a, b);
  ASSERT_FALSE(mismatch);
  EXPECT_EQ(mismatch.error().code, ErrorCode::BadInput);
  auto dark = check_static(a, cv::Mat(256, 256, CV_32FC3, cv::Scalar::all(0)));
  ASSERT_FALSE(dark);
  EXPECT_NE(dark.error().message.find("dark"), std::string::npos);
  auto flat = check_static(cv::Mat(256, 256, CV_32FC3, cv::Scalar::all(0.2)),
                           cv::Mat(256, 256, CV_32FC3, cv::Scalar::all(0.2)));
  ASSERT_FALSE(flat) << "a flat frame has nothing to align";
}

TEST(LightSources, FindsTheClippedLamps) {
  SimPairSpec s;
  s.light_sources = 3;
  s.source_flux = 5e4;
  auto p = render_pair(s);
  auto r = check_static(p.gt, p.flare);
  ASSERT_TRUE(r);
  int saturated = 0;
  for (const auto& l : r->gt_sources) saturated += l.saturated ? 1 : 0;
  EXPECT_GE(saturated, 2);
  EXPECT_GT(cv::countNonZero(r->flare_mask), 0);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

TEST(StaticCheck, ScratchStreaksAreFlareNotASceneChange) {
  // A scratched protective glass throws long streaks across the frame, far beyond the flare mask; they
  // are radial to the sources and only add light, so they must not read as a car or a person.
  for (const char* lens : {"scratch", "heavy"}) {
    sim::SimPairSpec s;
    s.flare_lens = lens;
    s.size = {1024, 683};
    s.source_flux = 6e4;
    auto p = sim::render_pair(s);
    auto r = check_static(p.gt, p.flare);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_FALSE(r->scene_change) << lens << ": " << r->reason;
    EXPECT_LT(std::hypot(r->dx, r->dy), 0.05) << lens;
  }
}

}  // namespace
}  // namespace flarerig
