// Three-way verdict and sigma of the static check on the hard cases, truth from the sim's known shifts.
#include <cmath>

#include <gtest/gtest.h>

#include "daemon/analysis/static_check.h"
#include "daemon/analysis/static_verdict.h"
#include "mocks/sim/hard_cases.h"

namespace flarerig {
namespace {

StaticCheckResult checked(double dx, double dy) {
  StaticCheckResult r;
  r.dx = dx;
  r.dy = dy;
  return r;
}

VerdictEvidence evidence(double sigma, int tiles = 12, double peak = 0.8) {
  VerdictEvidence e;
  e.motion.sigma_translation = sigma;
  e.motion.sigma_theta = 1e-6;
  e.motion.inliers = tiles;
  e.rotation_fitted = true;
  e.coarse_peak_ratio = 2;
  e.median_tile_peak = peak;
  return e;
}

TEST(StaticVerdictRule, IntervalInsideAboveOrAcrossTheLimit) {
  StaticCheckOptions o;  // limit 0.25 px, k 2, floor 0.015
  o.sigma_floor_px = 0;
  auto r = checked(0.20, 0);
  decide_verdict(r, o, evidence(0.02), nullptr, nullptr);  // 0.20 + 0.04 < 0.25
  EXPECT_EQ(r.verdict, StaticVerdict::Static);
  EXPECT_TRUE(r.is_static);
  EXPECT_TRUE(r.reason.empty() && r.advice.empty());
  r = checked(0.0, 0.30);
  decide_verdict(r, o, evidence(0.02), nullptr, nullptr);  // 0.30 - 0.04 > 0.25
  EXPECT_EQ(r.verdict, StaticVerdict::Moved);
  EXPECT_FALSE(r.is_static);
  EXPECT_NE(r.reason.find("camera moved"), std::string::npos) << r.reason;
  r = checked(0.24, 0);
  decide_verdict(r, o, evidence(0.02), nullptr, nullptr);
  EXPECT_EQ(r.verdict, StaticVerdict::Undetermined);
  EXPECT_FALSE(r.is_static);
  EXPECT_NE(r.reason.find("within 2 sigma"), std::string::npos) << r.reason;
  EXPECT_NE(r.advice.find("retake"), std::string::npos) << r.advice;
}

TEST(StaticVerdictRule, AdviceNamesWhatLimitsTheMeasurement) {
  StaticCheckOptions o;
  auto r = checked(0.1, 0);
  decide_verdict(r, o, evidence(0.1, 3), nullptr, nullptr);
  EXPECT_EQ(r.verdict, StaticVerdict::Undetermined);
  EXPECT_NE(r.advice.find("more texture"), std::string::npos) << r.advice;
  r = checked(0.1, 0);
  decide_verdict(r, o, evidence(0.1, 12, 0.1), nullptr, nullptr);
  EXPECT_NE(r.advice.find("longer exposure"), std::string::npos) << r.advice;
}

TEST(StaticVerdictRule, SceneChangeIsMovedWhateverTheMotion) {
  StaticCheckOptions o;
  auto r = checked(0.0, 0);
  r.scene_change = true;
  decide_verdict(r, o, evidence(0.01), nullptr, nullptr);
  EXPECT_EQ(r.motion_verdict, StaticVerdict::Static);
  EXPECT_EQ(r.verdict, StaticVerdict::Moved);
  EXPECT_NE(r.reason.find("scene changed"), std::string::npos);
}

// Each hard case at a shift well inside the limit and one well outside it: the check may say
// "undetermined" but never the wrong sure verdict, and the true error stays inside 3 sigma.
class HardCases : public ::testing::TestWithParam<sim::HardCase> {};

TEST_P(HardCases, NeverTheWrongSureVerdictAndSigmaCoversTheError) {
  const sim::HardCase c = GetParam();
  struct Shot {
    double dx, dy;
    bool moved;
  };
  for (const Shot shot :
       {Shot{0.06, -0.04, false}, Shot{-0.03, 0.12, false}, Shot{0.42, 0.2, true}, Shot{-0.3, -0.35, true}}) {
    const auto hp = sim::hard_case_pair(c, shot.dx, shot.dy, 31);
    const auto pair = sim::render_pair(hp.spec);
    auto r = check_static(pair.gt, pair.flare);
    ASSERT_TRUE(r) << sim::hard_case_name(c) << ": " << r.error().message;
    const std::string what = sim::hard_case_name(c) + " at (" + std::to_string(shot.dx) + ", " +
                             std::to_string(shot.dy) + "): " + to_string(r->motion_verdict) + " " + r->reason;
    if (!std::isfinite(r->sigma_px) && (c == sim::HardCase::HeavyFlare || c == sim::HardCase::FewPhotons)) {
      // Known limits (bench/RESULTS.md): some heavy-flare frames are clipped (nearly) everywhere; in the
      // few-photon frame (~5 e- facades at 512x512, halos over most of it) no band holds more structure than
      // noise. No measurement is undetermined with the reason and advice, never a sure verdict, never an error.
      EXPECT_EQ(r->verdict, StaticVerdict::Undetermined) << what;
      EXPECT_FALSE(r->advice.empty()) << what;
      continue;
    }
    ASSERT_TRUE(std::isfinite(r->sigma_px) && r->sigma_px > 0) << what;
    EXPECT_NE(r->motion_verdict, shot.moved ? StaticVerdict::Static : StaticVerdict::Moved) << what;
    // At ~5 e- a pixel sigma is itself noisy (bench/RESULTS.md: 75 % inside 2 sigma): 4 sigma there.
    const double bound = (c == sim::HardCase::FewPhotons ? 4 : 3) * r->sigma_px;
    EXPECT_LT(std::hypot(r->dx - hp.true_dx, r->dy - hp.true_dy), bound) << what << " sigma " << r->sigma_px;
    if (r->verdict == StaticVerdict::Undetermined) {
      EXPECT_FALSE(r->advice.empty()) << what;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(StaticCheck, HardCases, ::testing::ValuesIn(sim::all_hard_cases()),
                         [](const ::testing::TestParamInfo<sim::HardCase>& param) {
                           std::string name;
                           for (char ch : sim::hard_case_name(param.param))
                             if (std::isalnum(static_cast<unsigned char>(ch))) name += ch;
                           return name.substr(0, 40);
                         });

TEST(HardCasesCalibration, TwoSigmaCoversMostErrorsOnOrdinaryPairs) {
  // Measured ~90 % over 50 shifts a case (bench/RESULTS.md); 10 pairs here, so a looser bound.
  int within = 0, n = 0;
  for (int i = 0; i < 10; ++i) {
    const double dx = -0.35 + 0.07 * i, dy = 0.3 - 0.05 * i;
    const auto hp = sim::hard_case_pair(sim::HardCase::ExposureFlicker, dx, dy, 70 + static_cast<std::uint64_t>(i));
    const auto pair = sim::render_pair(hp.spec);
    auto r = check_static(pair.gt, pair.flare);
    ASSERT_TRUE(r) << r.error().message;
    within += (std::abs(r->dx - hp.true_dx) <= 2 * r->sigma_px) + (std::abs(r->dy - hp.true_dy) <= 2 * r->sigma_px);
    n += 2;
  }
  EXPECT_GE(within, n * 7 / 10) << within << " of " << n << " axis errors inside 2 sigma";
}

}  // namespace
}  // namespace flarerig
