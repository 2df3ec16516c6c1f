// Renderer: splat vs the full-FFT reference, energy bookkeeping, ghosts on the line through the centre,
// the sensor model and the sim camera's fault schedule.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig::sim {
namespace {

double relative_l1(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L1) / cv::norm(b, cv::NORM_L1);
}

optics::SimWorld small_world(const char* lens) {
  optics::SceneOptions o;
  o.size = {384, 256};
  o.seed = 21;
  o.light_sources = 4;
  optics::SimWorld w = optics::make_night_scene(o);
  w.lens = *optics::lens_preset(lens, 21);
  return w;
}

TEST(Renderer, SplatMatchesTheFullFftReference) {
  for (const char* lens : {"clean", "oil", "heavy"}) {
    optics::SimWorld w = small_world(lens);
    auto psf = optics::make_psf_set(w.lens, {});
    const cv::Mat ref = optics::render_reference(w, psf, {});
    const cv::Mat fast = optics::render_splat(w, psf, {});
    EXPECT_LT(relative_l1(fast, ref), 3e-3) << lens;
    optics::RenderOptions exact;
    exact.tail_factor = 1;                        // tail at full resolution
    exact.core_rank = 2 * exact.core_radius + 1;  // full-rank core
    EXPECT_LT(relative_l1(optics::render_splat(w, psf, {}, exact), ref), 1e-4) << lens << ": no shortcut = reference";
  }
}

// #13 part 4: the fast path against the FFT reference where it is hardest: a wide PSF (512 px support,
// the heavy lens: half its energy beyond 6 px, 2 % beyond 64 px), sources at the frame's edges and
// sources bright enough to saturate the sensor (their far tails dominate the frame), with and without a
// camera pose (without one the optical low-pass filter is folded into the PSF).
TEST(Renderer, SplatWithinOneThousandthOfTheFftReferenceForAWidePsf) {
  optics::SceneOptions o;
  o.size = {512, 384};
  o.seed = 21;
  o.light_sources = 5;
  optics::SimWorld w = optics::make_night_scene(o);
  w.lens = *optics::lens_preset("heavy", 21);
  w.sources.push_back({6.0, 200.0, 2.0, {4e5, 4e5, 4e5}});    // at the left edge, saturating
  w.sources.push_back({300.0, 4.5, 1.5, {2e4, 3e4, 1e4}});    // at the top edge
  w.sources.push_back({508.0, 380.0, 1.2, {1e4, 1e4, 2e4}});  // in the bottom-right corner
  w.sources.push_back({256.0, 190.0, 3.0, {1e6, 8e5, 6e5}});  // saturating, mid-frame
  optics::PupilGrid wide;
  wide.size = 512;
  const optics::PsfSet psf = optics::make_psf_set(w.lens, wide);
  for (const optics::Pose pose : {optics::Pose{}, optics::Pose{0.3, -0.2, 0}}) {
    optics::SceneFaults f;
    f.pose = pose;
    const cv::Mat ref = optics::render_reference(w, psf, f);
    const cv::Mat fast = optics::render_splat(w, psf, f);
    EXPECT_LT(relative_l1(fast, ref), 1e-3) << "pose dx " << pose.dx;
    // Per band too: no band may carry the error while the others hide it.
    std::vector<cv::Mat> a, b;
    cv::split(fast, a);
    cv::split(ref, b);
    for (int band = 0; band < 3; ++band) EXPECT_LT(relative_l1(a[band], b[band]), 1e-3) << "band " << band;
    // The saturating sources do saturate, and the edge sources are in the frame.
    const cv::Mat raw = optics::expose(fast, ExposureSettings{100, 1.0, 8, 35, "daylight"}, optics::SensorModel{}, 3);
    EXPECT_EQ(raw.at<cv::Vec3f>(190, 256)[1], 1.0f);
    EXPECT_EQ(raw.at<cv::Vec3f>(200, 6)[1], 1.0f);
    EXPECT_GT(ref.at<cv::Vec3f>(4, 300)[1], 100 * ref.at<cv::Vec3f>(60, 300)[1]) << "the top-edge source is lit";
  }
}

// The fast path folds the sensor's low-pass filter into a copy of the PSF and vignettes a copy of the
// background: the caller's world and PSF stay as they were, so a second render is the same image.
TEST(Renderer, SplatLeavesTheWorldAndThePsfUntouched) {
  optics::SimWorld w = small_world("oil");
  const optics::PsfSet psf = optics::make_psf_set(w.lens, {});
  const cv::Mat background = w.background.clone(), band = psf.band[1].clone();
  const cv::Mat first = optics::render_splat(w, psf, {});
  optics::GlassGeometry glass;
  glass.distance_mm = 12;
  optics::FieldPsf field(*optics::lens_preset("oil", 21, glass), {});
  const optics::SourcePsf at = [&](cv::Point2d p) -> const optics::PsfSet& { return field.at_pixel(p, w.size()); };
  optics::render_splat(w, field.at_shift({0, 0}), at, {});
  EXPECT_EQ(cv::norm(w.background, background, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(psf.band[1], band, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(optics::render_splat(w, psf, {}), first, cv::NORM_INF), 0.0);
}

TEST(Renderer, FftConvolutionConservesEnergyAwayFromBorders) {
  cv::Mat img(128, 128, CV_32F, cv::Scalar(0));
  img.at<float>(64, 64) = 1.0f;
  auto psf = optics::make_psf_set(*optics::lens_preset("clean", 1), {});
  cv::Mat small = psf.band[1](cv::Rect(96, 96, 65, 65)).clone();
  small /= cv::sum(small)[0];
  cv::Mat out = optics::fft_convolve(img, small);
  EXPECT_NEAR(cv::sum(out)[0], 1.0, 1e-5);
  cv::Point peak;
  cv::minMaxLoc(out, nullptr, nullptr, nullptr, &peak);
  EXPECT_EQ(peak, cv::Point(64, 64));
}

TEST(Renderer, GhostsLieOnTheLineThroughTheCentre) {
  optics::SceneOptions o;
  o.size = {512, 512};
  o.light_sources = 0;
  optics::SimWorld w = optics::make_night_scene(o);
  w.background.setTo(0);
  w.sources.push_back({380, 150, 2.0, {1e5, 1e5, 1e5}});
  w.ghosts = {{0.5, 10, 1e-3, {1, 1, 1}, 1.0}};
  auto psf = optics::make_psf_set(*optics::lens_preset("clean", 1), {});
  cv::Mat img = optics::render_splat(w, psf, {});
  // Expected ghost at c - k (s - c).
  const cv::Point2d c = w.centre(), s(380, 150), g = c - 0.5 * (s - c);
  std::vector<cv::Mat> bands;
  cv::split(img, bands);
  cv::Mat roi = bands[1](cv::Rect(static_cast<int>(g.x) - 20, static_cast<int>(g.y) - 20, 41, 41));
  cv::Moments m = cv::moments(roi);
  EXPECT_NEAR(m.m10 / m.m00 + static_cast<int>(g.x) - 20, g.x, 1.0);
  EXPECT_NEAR(m.m01 / m.m00 + static_cast<int>(g.y) - 20, g.y, 1.0);
}

TEST(Renderer, CameraBumpMovesTheSources) {
  const optics::Pose p{3.0, -2.0, 0.5};
  const cv::Point2d c(100, 100);
  cv::Point2d q = optics::apply_pose(p, {150, 100}, c);
  EXPECT_NEAR(q.x, 100 + 50 * std::cos(0.5 * CV_PI / 180) + 3, 1e-9);
  EXPECT_NEAR(q.y, 100 + 50 * std::sin(0.5 * CV_PI / 180) - 2, 1e-9);
}

TEST(Sensor, NoiseSaturationAndQuantisation) {
  cv::Mat flat(256, 256, CV_32FC1, cv::Scalar(0.4));
  ExposureSettings s{100, 1.0, 8, 35, "daylight"};
  optics::SensorModel m;
  cv::Mat out = optics::expose(flat, s, m, 1);
  cv::Scalar mean, sd;
  cv::meanStdDev(out, mean, sd);
  const double e = 0.4 * m.full_well_e;
  EXPECT_NEAR(mean[0], 0.4, 1e-3);
  EXPECT_NEAR(sd[0], std::sqrt(e + 9) / m.full_well_e, 0.1 * std::sqrt(e) / m.full_well_e);
  cv::Mat bright(8, 8, CV_32FC1, cv::Scalar(50.0));
  double mx = 0;
  cv::minMaxLoc(optics::expose(bright, s, m, 2), nullptr, &mx);
  EXPECT_EQ(mx, 1.0);
  const double v = out.at<float>(3, 3) * 65535.0;
  EXPECT_NEAR(v, std::round(v), 1e-3) << "16-bit levels";
}

TEST(SimCamera, FaultScheduleParsesAndApplies) {
  auto bad = parse_faults("wobble@2");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("known: bump"), std::string::npos);
  EXPECT_FALSE(parse_faults("bump"));
  EXPECT_FALSE(parse_faults("bump@0"));
  auto faults = parse_faults("bump@2:1.5:-0.5:0.1,drop@3,disconnect@4");
  ASSERT_TRUE(faults);
  ASSERT_EQ(faults->size(), 3u);
  EXPECT_DOUBLE_EQ((*faults)[0].bump.dx, 1.5);
  EXPECT_DOUBLE_EQ((*faults)[0].bump.rotation_deg, 0.1);

  auto world = std::make_shared<optics::SimWorld>(small_world("clean"));
  SimCameraOptions opt;
  opt.faults = *faults;
  SimCamera cam(world, opt);
  auto dir = std::filesystem::temp_directory_path() / ("flarerig-simcam-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  EXPECT_FALSE(cam.capture(dir / "x.png")) << "not open";
  ASSERT_TRUE(cam.open());
  ASSERT_TRUE(cam.capture(dir / "1.png"));
  EXPECT_TRUE(cam.pose().identity());
  ASSERT_TRUE(cam.capture(dir / "2.png"));
  EXPECT_DOUBLE_EQ(cam.pose().dx, 1.5);
  auto dropped = cam.capture(dir / "3.png");
  ASSERT_FALSE(dropped);
  EXPECT_TRUE(dropped.error().retryable);
  auto gone = cam.capture(dir / "4.png");
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, ErrorCode::Disconnected);
  EXPECT_FALSE(cam.capture(dir / "5.png")) << "stays gone until reopened";
  ASSERT_TRUE(cam.open());
  EXPECT_TRUE(cam.capture(dir / "5.png"));
  EXPECT_DOUBLE_EQ(cam.pose().dx, 1.5) << "a bump is permanent";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace flarerig::sim
