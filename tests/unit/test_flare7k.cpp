// Flare7K compatibility: evaluate.py's metrics against hand-computed values and skimage 0.19's own
// numbers, the mask colour code as extract_mask reads it, the streak mask measured against the sim's own
// streaks, and finding the export's tiles among a model's predictions.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/dataset/flare7k_masks.h"
#include "daemon/dataset/flare7k_metrics.h"
#include "daemon/dataset/predictions.h"
#include "drivers/core/image_io.h"
#include "daemon/optics/lens_state.h"
#include "daemon/optics/night_scene.h"
#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;
using namespace flarerig::flare7k;

TEST(Flare7kMetrics, PsnrIsSkimagesOnEveryValue) {
  cv::Mat gt(8, 8, CV_8UC3, cv::Scalar::all(100)), pred(8, 8, CV_8UC3, cv::Scalar::all(110));
  EXPECT_NEAR(psnr(gt, pred), 10 * std::log10(255.0 * 255.0 / 100.0), 1e-12) << "MSE 100 over every pixel and channel";
  pred.at<cv::Vec3b>(0, 0) = {100, 100, 100};
  EXPECT_NEAR(psnr(gt, pred), 10 * std::log10(255.0 * 255.0 / (100.0 * 63 / 64)), 1e-12);
  EXPECT_TRUE(std::isinf(psnr(gt, gt))) << "skimage: identical images are +inf";
}

TEST(Flare7kMetrics, SsimIsSkimagesUniformSevenBySevenSampleCovariance) {
  // Constant images: the contrast-structure term is C2 / C2 = 1, the luminance term with C1 = (0.01 * 255)^2.
  const double c1 = 2.55 * 2.55;
  cv::Mat x(16, 16, CV_8UC3, cv::Scalar::all(100)), y(16, 16, CV_8UC3, cv::Scalar::all(110));
  EXPECT_NEAR(ssim(x, y), (2 * 100.0 * 110 + c1) / (100.0 * 100 + 110.0 * 110 + c1), 1e-12);
  // A 7x7 image: one window (the 3 px border is cut), sample covariances (N - 1 = 48), by hand.
  cv::Mat a(7, 7, CV_8UC3), b(7, 7, CV_8UC3);
  double sa = 0, sb = 0;
  for (int i = 0; i < 49; ++i) {
    a.at<cv::Vec3b>(i / 7, i % 7) = cv::Vec3b::all(static_cast<uchar>(5 * i));
    b.at<cv::Vec3b>(i / 7, i % 7) = cv::Vec3b::all(static_cast<uchar>(255 - 5 * i));
    sa += 5 * i;
    sb += 255 - 5 * i;
  }
  const double ua = sa / 49, ub = sb / 49;
  double va = 0, vb = 0, vab = 0;
  for (int i = 0; i < 49; ++i) {
    va += (5 * i - ua) * (5 * i - ua) / 48;
    vb += (255 - 5 * i - ub) * (255 - 5 * i - ub) / 48;
    vab += (5 * i - ua) * (255 - 5 * i - ub) / 48;
  }
  const double c2 = 7.65 * 7.65;
  const double want = (2 * ua * ub + c1) * (2 * vab + c2) / ((ua * ua + ub * ub + c1) * (va + vb + c2));
  EXPECT_NEAR(ssim(a, b), want, 1e-12);
  EXPECT_NEAR(ssim(a, b), -0.9817831525294172, 1e-12) << "skimage 0.19 structural_similarity(a, b, multichannel=True)";
  EXPECT_TRUE(std::isnan(ssim(cv::Mat(6, 9, CV_8UC3, cv::Scalar::all(1)), cv::Mat(6, 9, CV_8UC3, cv::Scalar::all(1)))))
      << "skimage refuses images smaller than the window";
}

TEST(Flare7kMetrics, AgreeWithSkimageOnATexturedColourImage) {
  // x[i, j, c] = (37 i + 11 j + 50 c) % 256; y = x + ((7 i + 3 j + c) % 21 - 10), clipped (numpy's RGB order).
  cv::Mat x(20, 24, CV_8UC3), y(20, 24, CV_8UC3);
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 24; ++j)
      for (int c = 0; c < 3; ++c) {
        const int v = (37 * i + 11 * j + 50 * c) % 256;
        x.at<cv::Vec3b>(i, j)[2 - c] = static_cast<uchar>(v);  // BGR in memory: channel order does not change the mean
        y.at<cv::Vec3b>(i, j)[2 - c] = static_cast<uchar>(std::clamp(v + (7 * i + 3 * j + c) % 21 - 10, 0, 255));
      }
  EXPECT_NEAR(ssim(x, y), 0.9967662168715478, 1e-12) << "skimage 0.19.3";
  EXPECT_NEAR(psnr(x, y), 32.62181374384265, 1e-10) << "skimage 0.19.3";
}

TEST(Flare7kMetrics, MaskRegionsAreExtractMasksIncludingNumpysWrap) {
  cv::Mat mask(2, 3, CV_8UC3, cv::Scalar::all(0));
  mask.at<cv::Vec3b>(0, 0) = kLightSourceBgr;
  mask.at<cv::Vec3b>(0, 1) = kGlareBgr;
  mask.at<cv::Vec3b>(0, 2) = kStreakBgr;
  mask.at<cv::Vec3b>(1, 0) = {0, 255, 0};  // RGB [0,255,0]: numpy's uint8 R - G = 1
  const Regions r = regions_from_mask(mask);
  EXPECT_EQ(r.global.at<double>(0, 0), 0.0);
  EXPECT_EQ(r.glare.at<double>(0, 0) + r.streak.at<double>(0, 0), 0.0);
  EXPECT_EQ(r.glare.at<double>(0, 1), 1.0);
  EXPECT_EQ(r.streak.at<double>(0, 1), 0.0);
  EXPECT_EQ(r.global.at<double>(0, 1), 1.0);
  EXPECT_EQ(r.streak.at<double>(0, 2), 1.0);
  EXPECT_EQ(r.glare.at<double>(0, 2), 0.0);
  EXPECT_NEAR(r.streak.at<double>(1, 0), 1.0 / 255, 1e-15);
  EXPECT_EQ(r.global.at<double>(1, 1), 1.0) << "black: outside every light source";
}

TEST(Flare7kMetrics, MaskedPsnrByTheRegionsAreaAndEvaluatePysConstant) {
  // 100 px of glare, each off by 10 in every channel: the region's MSE is 100.
  cv::Mat gt(512, 512, CV_8UC3, cv::Scalar::all(50)), pred = gt.clone(), w(512, 512, CV_64F, cv::Scalar(0));
  w(cv::Rect(10, 10, 10, 10)).setTo(1.0);
  pred(cv::Rect(10, 10, 10, 10)).setTo(cv::Scalar::all(60));
  pred(cv::Rect(300, 300, 5, 5)).setTo(cv::Scalar::all(0));  // outside the region: no effect
  MaskedPsnr m = masked_psnr(gt, pred, w);
  EXPECT_NEAR(m.db, 10 * std::log10(255.0 * 255.0 / 100.0), 1e-10);
  EXPECT_NEAR(m.evaluate_py_db, m.db, 1e-10) << "evaluate.py is right on 512x512";
  EXPECT_EQ(m.area_px, 100.0);
  cv::Mat gt2(683, 1024, CV_8UC3, cv::Scalar::all(50)), pred2 = gt2.clone(), w2(683, 1024, CV_64F, cv::Scalar(0));
  w2(cv::Rect(10, 10, 10, 10)).setTo(1.0);
  pred2(cv::Rect(10, 10, 10, 10)).setTo(cv::Scalar::all(60));
  m = masked_psnr(gt2, pred2, w2);
  EXPECT_NEAR(m.db, 10 * std::log10(255.0 * 255.0 / 100.0), 1e-10)
      << "the frame size does not change the region's error";
  EXPECT_NEAR(m.evaluate_py_db - m.db, 10 * std::log10(1024.0 * 683 / (512.0 * 512)), 1e-10) << "+4.26 dB";
  // Fractional weights: (d w)^2 summed, over 3 * sum(w) values.
  w.setTo(0);
  w(cv::Rect(10, 10, 10, 10)).setTo(0.5);
  m = masked_psnr(gt, pred, w);
  EXPECT_NEAR(m.db, 10 * std::log10(255.0 * 255.0 * 3 * 50 / (300 * 100 * 0.25)), 1e-10);
  EXPECT_TRUE(std::isnan(masked_psnr(gt, pred, cv::Mat(512, 512, CV_64F, cv::Scalar(0))).db)) << "an empty region";
}

TEST(Flare7kMetrics, EncodedGtIsWhatPng8Writes) {
  cv::Mat linear(32, 48, CV_32FC3);
  cv::randu(linear, -0.1, 1.1);
  const fs::path p = fs::temp_directory_path() / ("flarerig-f7k-" + std::to_string(::getpid()) + ".png");
  ASSERT_TRUE(write_png8_srgb(p, linear));
  const cv::Mat read = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  fs::remove(p);
  EXPECT_EQ(cv::norm(read, encode_srgb8(linear), cv::NORM_INF), 0.0);
}

TEST(Predictions, FindWholeFramesFirstElseTheExportsTilesInOrder) {
  const fs::path d = fs::temp_directory_path() / ("flarerig-pred-idx-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  for (const char* f :
       {"a.png", "a.jpg", "b_y00000_x00512.png", "b_y00000_x00000.png", "b_y00171_x00000.PNG", "c.txt", "b_y1_x1.png"})
    std::ofstream(d / f) << "x";
  const PredictionIndex idx(d);
  auto a = idx.find("a");
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].path.filename(), "a.png");
  EXPECT_FALSE(a[0].tile);
  auto b = idx.find("b");
  ASSERT_EQ(b.size(), 3u) << "5-digit tile names only";
  EXPECT_EQ(b[0].label, "b_y00000_x00000");
  EXPECT_EQ(b[1].at, cv::Point(512, 0));
  EXPECT_EQ(b[2].at, cv::Point(0, 171));
  EXPECT_TRUE(b[2].tile);
  EXPECT_TRUE(idx.find("c").empty());
  fs::remove_all(d);
}

// The sim's own streaks: the same scene through a heavy lens (oil + dust + scratches) and through the same
// lens without its scratches; the scratches' diffraction is the difference. A true streak pixel is one
// where that difference is most of the light the flare adds.
struct StreakScore {
  int tp = 0, fp = 0, fn = 0;
  double precision() const { return tp / std::max(1.0, double(tp + fp)); }
  double recall() const { return tp / std::max(1.0, double(tp + fn)); }
};

StreakScore score_streaks(const std::string& preset) {
  int tp = 0, fp = 0, fn = 0;
  for (std::uint64_t seed : {3u, 7u, 11u}) {
    optics::SceneOptions so;
    so.size = {512, 384};
    so.seed = seed;
    so.light_sources = 5;
    optics::SimWorld world = optics::make_night_scene(so);
    world.ghosts.clear();
    ExposureSettings es{400, 0.25, 8.0, 35.0, "daylight"};
    optics::SensorModel sensor;
    sensor.noise_scale = 0;
    auto render = [&](const optics::LensState& lens) {
      world.lens = lens;
      return to_luminance(
          optics::expose(optics::render_splat(world, optics::make_psf_set(lens, {}), {}), es, sensor, seed));
    };
    const cv::Mat gt = render(*optics::lens_preset("clean", seed));
    const optics::LensState heavy = *optics::lens_preset(preset, seed + 1);
    EXPECT_FALSE(heavy.scratches.empty());
    optics::LensState unscratched = heavy;
    unscratched.scratches.clear();
    const cv::Mat fl = render(heavy), fl_no_streaks = render(unscratched);
    cv::Mat g, f, f0;
    cv::GaussianBlur(gt, g, cv::Size(), 1.0);
    cv::GaussianBlur(fl, f, cv::Size(), 1.0);
    cv::GaussianBlur(fl_no_streaks, f0, cv::Size(), 1.0);
    const cv::Mat streak_light = f - f0, other_light = cv::max(f0 - g, 0.0);
    const PairMaskSet m = pair_mask_set(gt, fl);
    const cv::Mat truth = (streak_light > other_light) & (streak_light > 0.01) & ~m.sources;
    if (std::getenv("FLARERIG_DEBUG_STREAK")) {
      double smax = 0, omax = 0;
      cv::minMaxLoc(streak_light, nullptr, &smax);
      cv::minMaxLoc(other_light, nullptr, &omax);
      std::printf("seed %d: truth %d px, mask %d px, streak light max %.4f, other light max %.4f, sources %d px\n",
                  int(seed), cv::countNonZero(truth), cv::countNonZero(m.streak), smax, omax,
                  cv::countNonZero(m.sources));
      cv::Mat vis;
      cv::merge(std::vector<cv::Mat>{m.streak, truth, m.sources / 4}, vis);
      cv::imwrite("/tmp/streak_" + std::to_string(seed) + ".png", vis);
      cv::Mat sl;
      cv::Mat(cv::min(cv::max(streak_light * 20, 0.0), 1.0)).convertTo(sl, CV_8U, 255);
      cv::imwrite("/tmp/streaklight_" + std::to_string(seed) + ".png", sl);
    }
    tp += cv::countNonZero(m.streak & truth);
    fp += cv::countNonZero(m.streak & ~truth);
    fn += cv::countNonZero(truth & ~m.streak);
  }
  return {tp, fp, fn};
}

TEST(StreakMask, FindsTheSimsScratchStreaksAndLittleElse) {
  for (const char* preset : {"scratch", "heavy"}) {
    const StreakScore s = score_streaks(preset);
    std::printf(
        "streak mask on the sim, lens %s (3 scenes of 512x384, 5 sources): precision %.3f recall %.3f (%d true, %d "
        "false, %d missed px)\n",
        preset, s.precision(), s.recall(), s.tp, s.fp, s.fn);
    EXPECT_GT(s.tp, 0) << preset;
    if (std::string(preset) ==
        "scratch") {  // streaks alone: what the mask marks is streak; it keeps their cores, not their faint flanks
      EXPECT_GT(s.precision(), 0.9);
      EXPECT_GT(s.recall(), 0.3);
    }
    // heavy (oil + dust + 2 scratches): the streaks are a small part of the added light (<= 0.14 against a
    // halo up to 0.9) and the mask does not isolate them (measured precision 0.08, recall 0.06): docs/dataset.md.
  }
}

}  // namespace
}  // namespace flarerig
