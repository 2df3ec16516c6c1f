// The noise-aware extraction of a scattering template (template_extraction.h) on a fixed-seed pair made
// here, apart from mocks/sim: a night scene with lit windows and one clipped lamp, a known flare layer
// (halo + radial streaks), sensor noise read_var + gain * I on both frames, the flare frame moved by a
// sub-pixel shift and a small rotation. Noise in, no speckle out; windows in the GT, none in the template.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/synth/template_extraction.h"

namespace flarerig::synth {
namespace {

constexpr int kSize = 384;
constexpr double kReadVar = 2.5e-5, kGain = 2e-3;  // sigma 0.005 at black, ~0.016 at 0.1
const cv::Point2d kLamp(190.3, 201.7);

cv::Mat lum(const cv::Mat& bgr) {
  cv::Mat y;
  cv::transform(bgr, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  return y;
}

cv::Mat scene() {
  cv::Mat gt(kSize, kSize, CV_32FC3, cv::Scalar(0.02, 0.018, 0.015));
  cv::rectangle(gt, cv::Rect(20, 40, 150, 330), cv::Scalar(0.05, 0.05, 0.05), cv::FILLED);
  cv::rectangle(gt, cv::Rect(240, 60, 130, 310), cv::Scalar(0.04, 0.045, 0.05), cv::FILLED);
  std::mt19937 rng(11);
  for (int y = 50; y < 360; y += 14)
    for (int x = 28; x < 360; x += 12) {
      if ((x > 165 && x < 245) || rng() % 3 == 0) continue;
      const double v = 0.25 + 0.4 * (rng() % 100) / 100.0;
      cv::rectangle(gt, cv::Rect(x, y, 6, 8), cv::Scalar(0.7 * v, 0.85 * v, v), cv::FILLED);
    }
  cv::circle(gt, cv::Point(190, 202), 4, cv::Scalar(1, 1, 1), cv::FILLED, cv::LINE_AA);
  return gt;
}

// Halo (Moffat) and eight radial streaks falling as 1/r, tinted: what the degraded lens adds.
cv::Mat flare_layer() {
  cv::Mat f(kSize, kSize, CV_32FC3);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const double dx = x - kLamp.x, dy = y - kLamp.y, r = std::hypot(dx, dy);
      const double halo = 0.25 * std::pow(1 + (r / 18) * (r / 18), -1.5);
      const double a = std::atan2(dy, dx);
      const double streak = 0.06 * std::pow(std::cos(4 * a), 40) * 20 / (20 + r);
      const double v = halo + streak;
      f.at<cv::Vec3f>(y, x) =
          cv::Vec3f(static_cast<float>(1.1 * v), static_cast<float>(v), static_cast<float>(0.85 * v));
    }
  return f;
}

cv::Mat noisy(const cv::Mat& clean, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, 1);
  cv::Mat out = clean.clone();
  for (auto it = out.begin<cv::Vec3f>(); it != out.end<cv::Vec3f>(); ++it)
    for (int c = 0; c < 3; ++c)
      (*it)[c] = std::clamp(
          (*it)[c] + n(rng) * static_cast<float>(std::sqrt(kReadVar + kGain * std::max((*it)[c], 0.f))), 0.f, 1.f);
  return out;
}

// The flare frame: the scene moved by `m` (GT pixel p lands at R (p - c) + c + t).
cv::Mat moved(const cv::Mat& clean, const PairMotion& m) {
  const double th = m.rotation_deg * CV_PI / 180, c = std::cos(th), s = std::sin(th), cx = (kSize - 1) / 2.0, cy = cx;
  const cv::Matx23d forward(c, -s, cx + m.dx - (c * cx - s * cy), s, c, cy + m.dy - (s * cx + c * cy));
  cv::Mat out;
  cv::warpAffine(clean, out, cv::Mat(forward), clean.size(), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
  return out;
}

struct Pair {
  cv::Mat gt, flare, truth;
  PairMotion motion{0.37, -0.21, 0.02};
};

Pair make_pair() {
  Pair p;
  const cv::Mat clean = scene();
  p.truth = flare_layer();
  p.gt = noisy(clean, 1);
  p.flare = noisy(moved(clean + p.truth, p.motion), 2);
  return p;
}

cv::Mat edges(const cv::Mat& y) {
  cv::Mat gx, gy;
  cv::Sobel(y, gx, CV_32F, 1, 0);
  cv::Sobel(y, gy, CV_32F, 0, 1);
  return gx.mul(gx) + gy.mul(gy);
}

double correlation(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa, mask);
  cv::meanStdDev(b, mb, sb, mask);
  const double cov = cv::mean(cv::Mat((a - ma[0]).mul(b - mb[0])), mask)[0];
  return cov / (sa[0] * sb[0]);
}

cv::Mat interior() {  // away from the frame border and the clipped lamp
  cv::Mat m(kSize, kSize, CV_8U, cv::Scalar(0));
  cv::rectangle(m, cv::Rect(8, 8, kSize - 16, kSize - 16), cv::Scalar(255), cv::FILLED);
  cv::circle(m, cv::Point(190, 202), 9, cv::Scalar(0), cv::FILLED);
  return m;
}

TEST(TemplateExtraction, AlignmentUndoesTheStoredMotion) {
  const cv::Mat clean = scene();
  const PairMotion m{2.6, -1.3, 0.1};
  const cv::Mat back = align_flare_to_gt(moved(clean, m), m);
  const cv::Mat diff = cv::abs(lum(back) - lum(clean));
  EXPECT_LT(cv::mean(diff, interior())[0], 0.01);  // bilinear resampling of 1-px window edges
  const cv::Mat unaligned = cv::abs(lum(moved(clean, m)) - lum(clean));
  EXPECT_GT(cv::mean(unaligned, interior())[0], 5 * cv::mean(diff, interior())[0]);
}

TEST(TemplateExtraction, NoiseInNoSpeckleOut) {
  const Pair p = make_pair();
  const ExtractedFlare e = extract_added_flare(p.gt, p.flare, p.motion);
  EXPECT_TRUE(e.gt_noise.measured);
  const cv::Mat truth_y = lum(p.truth), got_y = lum(e.added),
                raw_y = lum(cv::max(align_flare_to_gt(p.flare, p.motion) - p.gt, 0.0));
  // Where the lens added less than a tenth of the noise, a pixel above two of its sigmas is speckle.
  const cv::Mat dark = (truth_y < 0.1 * e.sigma) & interior();
  ASSERT_GT(cv::countNonZero(dark), 20000);
  const double raw_speckle =
      cv::countNonZero((raw_y > 2 * e.sigma) & dark) / static_cast<double>(cv::countNonZero(dark));
  const double speckle = cv::countNonZero((got_y > 2 * e.sigma) & dark) / static_cast<double>(cv::countNonZero(dark));
  EXPECT_GT(raw_speckle, 0.01) << "the raw difference carries both frames' noise";
  EXPECT_LT(speckle, 0.001) << "raw " << raw_speckle;
  // Colour: the chroma of the flare, not of the noise (blue share of the luminance where the flare is).
  const cv::Mat halo = (truth_y > 0.01) & interior();
  std::vector<cv::Mat> c;
  cv::split(e.added, c);
  cv::Mat ratio = c[0] / cv::max(got_y, 1e-6);
  cv::Scalar mean, sd, raw_mean, raw_sd;
  cv::meanStdDev(ratio, mean, sd, halo);
  std::vector<cv::Mat> rc;
  cv::split(cv::max(align_flare_to_gt(p.flare, p.motion) - p.gt, 0.0), rc);
  cv::meanStdDev(cv::Mat(rc[0] / cv::max(raw_y, 1e-6)), raw_mean, raw_sd, halo & (raw_y > 0));
  EXPECT_NEAR(mean[0], 1.1, 0.08);
  EXPECT_LT(sd[0], 0.1) << "no coloured confetti";
  EXPECT_GT(raw_sd[0], 3 * sd[0]) << "the raw difference's colour is mostly noise";
  // What is left is the flare: correlation with the true layer where it is.
  const cv::Mat reach = (truth_y > 0.002) & interior();
  EXPECT_GT(correlation(got_y, truth_y, reach), 0.97);
  EXPECT_GT(correlation(got_y, truth_y, reach), correlation(raw_y, truth_y, reach));
}

TEST(TemplateExtraction, WindowsInTheGtNoneInTheTemplate) {
  const Pair p = make_pair();
  const cv::Mat gt_edges = edges(lum(p.gt));
  cv::Mat structure = (gt_edges > 0.02) & interior();
  ASSERT_GT(cv::countNonZero(structure), 3000);
  cv::Mat on;
  structure.convertTo(on, CV_32F, 1 / 255.0);
  auto residual = [&](const cv::Mat& added) {
    return cv::sum(edges(lum(added) - lum(p.truth)).mul(on))[0] / cv::sum(gt_edges.mul(on))[0];
  };
  const ExtractedFlare aligned = extract_added_flare(p.gt, p.flare, p.motion);
  const ExtractedFlare unaligned = extract_added_flare(p.gt, p.flare, PairMotion{});
  EXPECT_LT(residual(aligned.added), 0.02);
  EXPECT_GT(residual(unaligned.added), 3 * residual(aligned.added))
      << "the stored motion is what takes the windows out";
  // The clipped lamp of the GT is left out and filled, never a hole or a negative.
  EXPECT_GT(cv::countNonZero(aligned.gt_clipped), 20);
  double low = 0;
  cv::minMaxLoc(aligned.added.reshape(1), &low);
  EXPECT_GE(low, 0.0);
  EXPECT_GT(cv::mean(lum(aligned.added), aligned.gt_clipped)[0], 0.1) << "the core is filled from the halo around it";
}

}  // namespace
}  // namespace flarerig::synth
