// ISP-aware composition (--isp): the flare is added to scene-linear light, the auto exposure is pulled
// down when the flare raises the frame's mean (so the background darkens), and the tone curve is applied
// once, to the sum — checked against the laws in compose.h and against the two wrong orders.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/unit/test_synth_helpers.h"

namespace flarerig::synth {
namespace {
using namespace synth_test;

struct Case {
  ComposedPair isp, plain;
  double raw_background = 0;  // the uniform background, scene-linear (inverse tone of its display value)
  double display_background = 0;
};

// One source at the centre on a uniform grey, augmentations neutral (no gain, noise, colour shift or
// offset; blur 0.1 px), sRGB transfer: every layer can be predicted.
Case compose_case(double intensity, double scale, int grey) {
  auto sim = make_sim_template_source(64 << 20);
  auto t = sim->scattering(0);
  EXPECT_TRUE(t.has_value());
  PairPlan plan;
  SourcePlan s;
  s.at = {256, 256};
  s.intensity = intensity;
  s.scale = scale;
  plan.sources = {s};
  plan.augment.transfer.srgb = true;
  plan.augment.blur_sigma = 0.1;
  ComposeInputs in;
  in.plan = &plan;
  in.background = cv::Mat(512, 512, CV_8UC3, cv::Scalar::all(grey));
  in.scattering = {*t};
  in.centre = {255.5, 255.5};
  in.keep_light_source = false;
  Case c;
  in.isp = true;
  c.isp = *compose_pair(in);
  in.isp = false;
  c.plain = *compose_pair(in);
  const double v = grey / 255.0;
  c.display_background = v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
  c.raw_background = inverse_tone_curve(c.display_background);
  return c;
}

cv::Mat smoothstep(const cv::Mat& x) {
  cv::Mat y;
  x.convertTo(y, -1, -2.0, 3.0);
  return x.mul(x).mul(y);
}

double mean_abs(const cv::Mat& a, const cv::Mat& b) { return cv::sum(cv::mean(cv::abs(a - b)))[0] / 3; }

TEST(SynthIsp, TheToneCurveAndItsInverseRoundTrip) {
  for (double y = 0; y <= 1.0; y += 1.0 / 64) EXPECT_NEAR(tone_curve(inverse_tone_curve(y)), y, 1e-12);
  EXPECT_LT(tone_curve(0.25), 0.25);  // an S-curve: shadows down, highlights up
  EXPECT_GT(tone_curve(0.75), 0.75);
}

TEST(SynthIsp, AFlareThatRaisesTheMeanPullsTheExposureDownAndTheToneCurveFollowsTheAddition) {
  const Case c = compose_case(60, 1.5, 110);
  const IspRecord& r = c.isp.isp;
  ASSERT_TRUE(r.applied);
  EXPECT_FALSE(c.plain.isp.applied);
  // The law: metered means before / after the flare, and the exposure they give.
  EXPECT_NEAR(r.metered_background, c.raw_background, 1e-4);
  const cv::Mat flare = c.isp.scattering;  // neutral augmentations: the finished flare is this layer (blur 0.1 px)
  const cv::Mat scene = cv::Mat(flare.size(), CV_32FC3, cv::Scalar::all(c.raw_background)) + flare;
  const cv::Scalar with = cv::mean(cv::min(scene, 1.0));
  EXPECT_NEAR(r.metered_with_flare, 0.0722 * with[0] + 0.7152 * with[1] + 0.2126 * with[2], 2e-4);
  EXPECT_NEAR(r.exposure, std::clamp(r.metered_background / r.metered_with_flare, IspLaws::kMinExposure, 1.0), 1e-12);
  ASSERT_LT(r.exposure, 0.95) << "a bright flare must pull the exposure down";
  // The background far from the flare darkens: tone(e x raw), below the plain composition's background.
  const double far = c.isp.background.at<cv::Vec3f>(4, 4)[1];
  EXPECT_NEAR(far, tone_curve(r.exposure * c.raw_background), 1e-5);
  EXPECT_NEAR(c.plain.background.at<cv::Vec3f>(4, 4)[1], c.display_background, 1e-6);
  EXPECT_LT(far, c.display_background - 0.01);
  // input = tone(clip(e (bg + flare))): the tone curve once, after the addition ...
  const cv::Mat expected = smoothstep(cv::min(scene * r.exposure, 1.0));
  const double right = mean_abs(c.isp.input, expected);
  EXPECT_LT(right, 1e-3);
  // ... not before it (flare added to the toned background), nor twice.
  const cv::Mat before = cv::min(c.isp.background + flare * r.exposure, 1.0);
  const cv::Mat twice = smoothstep(expected);
  EXPECT_GT(mean_abs(c.isp.input, before), 5 * right + 1e-3);
  EXPECT_GT(mean_abs(c.isp.input, twice), 5 * right + 1e-3);
  // w/oL: the GT is the processed background; the flare output is what the lens added on top of it.
  EXPECT_EQ(cv::countNonZero(cv::Mat(cv::abs(c.isp.gt - c.isp.background)).reshape(1) > 0), 0);
  EXPECT_EQ(
      cv::countNonZero(cv::Mat(cv::abs(c.isp.flare - cv::max(c.isp.input - c.isp.background, 0.0))).reshape(1) > 1e-7),
      0);
}

TEST(SynthIsp, ADarkFrameLeavesTheExposureAtTheAeLimit) {
  const Case c = compose_case(0.8, 0.5, 0);  // a black sky and a faint flare: the metered mean stays below kDarkMean
  ASSERT_LT(c.isp.isp.metered_with_flare, IspLaws::kDarkMean);
  EXPECT_EQ(c.isp.isp.exposure, 1.0);
  // e = 1: the background comes back as it went in (unprocess, then the tone curve).
  EXPECT_NEAR(c.isp.background.at<cv::Vec3f>(4, 4)[1], c.display_background, 1e-5);
}

TEST(SynthIsp, TheRunRecordsTheIspInEveryMeta) {
  const auto bg = fresh_dir("isp_bg");
  cv::imwrite((bg / "grey.png").string(), cv::Mat(560, 560, CV_8UC3, cv::Scalar::all(90)));
  auto o = sim_options(bg, Variant::Mr);
  o.isp = true;
  o.count = 2;
  o.out = fresh_dir("isp_out");
  auto r = run_synth(o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  std::ifstream f(o.out / "meta" / "000001.json");
  const auto meta = nlohmann::json::parse(f);
  ASSERT_TRUE(meta["isp"].is_object());
  EXPECT_GT(meta["isp"]["exposure"].get<double>(), 0.0);
  EXPECT_LE(meta["isp"]["exposure"].get<double>(), 1.0);
  std::ifstream m(o.out / "manifest.json");
  EXPECT_EQ(nlohmann::json::parse(m)["isp"], true);
  o.isp = false;
  o.out = fresh_dir("plain_out");
  ASSERT_TRUE(run_synth(o).has_value());
  std::ifstream g(o.out / "meta" / "000001.json");
  EXPECT_TRUE(nlohmann::json::parse(g)["isp"].is_null());
}

}  // namespace
}  // namespace flarerig::synth
