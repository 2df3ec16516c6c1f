// Pupil/PSF physics: Parseval, energy normalisation, the shift theorem, what degradations do to the PSF.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/optics/pupil_psf.h"

namespace flarerig::sim {
namespace {

double encircled(const cv::Mat& psf, int radius) {
  const int c = psf.rows / 2;
  double e = 0;
  for (int y = c - radius; y <= c + radius; ++y)
    for (int x = c - radius; x <= c + radius; ++x)
      if ((x - c) * (x - c) + (y - c) * (y - c) <= radius * radius) e += psf.at<float>(y, x);
  return e;
}

TEST(PupilPsf, ParsevalHoldsToOnePartPerMillion) {
  for (const auto& name : optics::lens_preset_names()) {
    auto lens = optics::lens_preset(name, 5);
    ASSERT_TRUE(lens);
    cv::Mat pupil = optics::make_pupil(*lens, {}, 540);
    const double pupil_energy = cv::norm(pupil, cv::NORM_L2SQR);
    const double psf_energy = cv::sum(optics::raw_intensity(pupil))[0];
    const double n2 = static_cast<double>(pupil.total());
    EXPECT_NEAR(psf_energy / (n2 * pupil_energy), 1.0, 1e-6) << name;
  }
}

TEST(PupilPsf, EveryBandIsEnergyNormalised) {
  auto set = optics::make_psf_set(*optics::lens_preset("heavy", 2), {});
  for (const auto& b : set.band) {
    EXPECT_NEAR(cv::sum(b)[0], 1.0, 1e-6);
    double mn = 0;
    cv::minMaxLoc(b, &mn);
    EXPECT_GE(mn, 0.0);
  }
}

TEST(PupilPsf, TiltedPupilShiftsThePsf) {
  auto lens = *optics::lens_preset("dust", 3);
  cv::Mat pupil = optics::make_pupil(lens, {}, 540);
  cv::Mat psf = optics::psf_from_pupil(pupil);
  cv::Mat tilted = pupil.clone();
  optics::tilt_pupil(tilted, 5, -3);
  cv::Mat moved = optics::psf_from_pupil(tilted);
  // Integer tilts shift circularly by exactly (5, -3) pixels.
  double max_diff = 0, max_val = 0;
  const int n = psf.rows;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double expect = psf.at<double>((y + 3) % n, (x - 5 + n) % n);
      max_diff = std::max(max_diff, std::abs(moved.at<double>(y, x) - expect));
      max_val = std::max(max_val, expect);
    }
  EXPECT_LT(max_diff / max_val, 1e-9);
}

TEST(PupilPsf, CleanLensIsADiffractionLimitedAiryCore) {
  auto set = optics::make_psf_set(*optics::lens_preset("clean", 1), {});
  const cv::Mat& g = set.band[1];
  cv::Point peak;
  cv::minMaxLoc(g, nullptr, nullptr, nullptr, &peak);
  EXPECT_EQ(peak, cv::Point(g.cols / 2, g.rows / 2));
  // Oversampling 2: the first Airy zero sits at 1.22 * 2 = 2.44 px; ~84 % of the energy inside it.
  EXPECT_NEAR(encircled(g, 3), 0.86, 0.06);
  // Longer wavelength, wider core.
  EXPECT_LT(encircled(set.band[2], 2), encircled(set.band[0], 2));
}

TEST(PupilPsf, DegradationsMoveEnergyIntoTheTails) {
  const double clean = encircled(optics::make_psf_set(*optics::lens_preset("clean", 1), {}).band[1], 4);
  for (const char* name : {"oil", "dust", "fingerprint", "heavy"}) {
    const double degraded = encircled(optics::make_psf_set(*optics::lens_preset(name, 1), {}).band[1], 4);
    EXPECT_LT(degraded, clean - 0.01) << name;
  }
  EXPECT_LT(encircled(optics::make_psf_set(*optics::lens_preset("heavy", 1), {}).band[1], 4),
            encircled(optics::make_psf_set(*optics::lens_preset("oil", 1), {}).band[1], 4));
}

TEST(PupilPsf, DegradedPsfIsRegisteredToTheCleanOne) {
  // The sim promises: no camera motion => no image motion, even though oil contains a tilt.
  auto clean = optics::make_psf_set(*optics::lens_preset("clean", 1), {}).band[1];
  auto oil = optics::make_psf_set(*optics::lens_preset("oil", 4), {}).band[1];
  cv::Mat a, b;
  clean.convertTo(a, CV_64F);
  oil.convertTo(b, CV_64F);
  cv::Point2d s = cv::phaseCorrelate(a, b);
  EXPECT_LT(std::hypot(s.x, s.y), 0.1);
}

TEST(LensPresets, UnknownNameIsAClearError) {
  auto l = optics::lens_preset("butter", 1);
  ASSERT_FALSE(l);
  EXPECT_NE(l.error().message.find("known: clean"), std::string::npos);
}

}  // namespace
}  // namespace flarerig::sim
