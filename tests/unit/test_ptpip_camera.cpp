// The gphoto2 driver end to end through the real libgphoto2, against the PTP/IP camera simulator on
// loopback: open, settings lock and read-back, several shots in one session, and every fault the
// simulator can inject mapped to flarerig's errors and recovered from. HOME is a fresh directory per
// test (libgphoto2 writes $HOME/.gphoto/settings). Every test is bounded by ctest's timeout and by the
// driver's own capture deadline.
#include <chrono>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/core/image_io.h"
#include "drivers/gphoto2/gphoto2_camera.h"
#include "mocks/ptpip/ptpip_camera.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;
using ptpip::PtpIpCamera;
using ptpip::PtpIpCameraOptions;
using ptpip::PtpIpFaults;

class PtpIp : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("flarerig-ptpip-test-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "home");
    ::setenv("HOME", (dir_ / "home").c_str(), 1);
  }
  void TearDown() override {
    camera_.reset();
    sim_.reset();
    fs::remove_all(dir_);
  }
  GPhoto2Camera& connect(PtpIpCameraOptions o = {}) {
    if (o.size == cv::Size(640, 427)) o.size = {320, 214};  // small frames: the tests are about the link
    auto s = PtpIpCamera::start(o);
    EXPECT_TRUE(s) << s.error().message;
    sim_ = std::move(*s);
    camera_ = std::make_unique<GPhoto2Camera>(sim_->gphoto2_port());
    camera_->set_capture_timeout(std::chrono::seconds(4));
    auto opened = camera_->open();
    EXPECT_TRUE(opened) << opened.error().message;
    return *camera_;
  }
  Result<Frame> shoot(const std::string& name) { return camera_->capture(dir_ / name); }

  fs::path dir_;
  std::unique_ptr<PtpIpCamera> sim_;
  std::unique_ptr<GPhoto2Camera> camera_;
};

PtpIpFaults faults_with(void (*set)(PtpIpFaults&)) {
  PtpIpFaults f;
  set(f);
  return f;
}

ExposureSettings manual(int iso, double shutter, double f) {
  ExposureSettings e;
  e.iso = iso;
  e.shutter_s = shutter;
  e.aperture_f = f;
  return e;
}

TEST_F(PtpIp, OpensReadsAndLocksSettingsWithReadBack) {
  auto& cam = connect();
  auto info = cam.info();
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(info->model, "PTP/IP Camera");
  EXPECT_EQ(info->serial, "FRPTPIP0001");
  auto s = cam.settings();
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->iso, 100);
  EXPECT_NEAR(s->shutter_s, 1.0 / 60, 1e-3);
  EXPECT_DOUBLE_EQ(s->aperture_f, 8.0);
  ASSERT_TRUE(cam.lock(manual(800, 1.0 / 100, 5.6)));
  s = cam.settings();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->iso, 800);
  EXPECT_NEAR(s->shutter_s, 0.01, 1e-6);
  EXPECT_DOUBLE_EQ(s->aperture_f, 5.6);
  // Lock also put the body in M and manual focus (the driver matched the choices by name).
  auto lines = cam.config_lines();
  ASSERT_TRUE(lines);
  auto has = [&](const std::string& l) { return std::find(lines->begin(), lines->end(), l) != lines->end(); };
  EXPECT_TRUE(has("expprogram = M"));
  EXPECT_TRUE(has("focusmode = Manual"));
  // A value the body does not offer is refused before anything is sent, with what it offers.
  auto bad = cam.lock(manual(123, 0.01, 5.6));
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::BadInput);
  EXPECT_NE(bad.error().message.find("offers"), std::string::npos) << bad.error().message;
}

TEST_F(PtpIp, SeveralShotsInOneSessionFollowTheExposure) {
  auto& cam = connect();
  ASSERT_TRUE(cam.lock(manual(400, 1.0 / 20, 8)));
  auto a = shoot("a.tif");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(cam.lock(manual(400, 1.0 / 4, 8)));
  auto b = shoot("b.tif");
  ASSERT_TRUE(b) << b.error().message;
  auto c = shoot("c.tif");
  ASSERT_TRUE(c) << c.error().describe();
  EXPECT_EQ(cam.file_extension(), ".tif");
  EXPECT_EQ(a->linear.cols, 320);
  EXPECT_EQ(a->linear.rows, 214);
  EXPECT_NEAR(b->metadata.exposure.shutter_s, 0.25, 1e-6);
  // 5x the exposure: 5x the signal where neither frame is clipped (the sim sensor is linear).
  cv::Mat la, lb;
  cv::extractChannel(a->linear, la, 1);
  cv::extractChannel(b->linear, lb, 1);
  const cv::Mat unclipped = lb < 0.8;
  const double ma = cv::mean(la, unclipped)[0], mb = cv::mean(lb, unclipped)[0];
  EXPECT_NEAR(mb / ma, 5.0, 0.6) << ma << " " << mb;
  EXPECT_EQ(sim_->stats().captures, 3);
  EXPECT_EQ(sim_->stats().sessions, 1) << "one session for the whole series";
}

// A camera that behaves like a camera: the f-number sets the pupil (a smaller pupil, a wider PSF) and
// ISO the gain (more noise at the same exposure).
TEST_F(PtpIp, FNumberChangesThePsfAndIsoTheNoise) {
  PtpIpCameraOptions o;
  o.source_flux = 300;  // dim lamps: unclipped cores at the shortest exposures
  auto& cam = connect(o);
  // Spread of the brightest point source: energy 3..12 px out over energy within 3 px (background removed).
  auto spread = [](const cv::Mat& linear) {
    cv::Mat l;
    cv::extractChannel(linear, l, 1);
    double peak = 0;
    cv::Point at;
    cv::minMaxLoc(l, nullptr, &peak, nullptr, &at);
    cv::Mat sorted = l.reshape(1, 1).clone();
    cv::sort(sorted, sorted, cv::SORT_ASCENDING);
    const double bg = sorted.at<float>(0, sorted.cols / 2);
    double in = 0, out = 0;
    for (int y = std::max(0, at.y - 12); y <= std::min(l.rows - 1, at.y + 12); ++y)
      for (int x = std::max(0, at.x - 12); x <= std::min(l.cols - 1, at.x + 12); ++x) {
        const double v = std::max(0.0, l.at<float>(y, x) - bg);
        (std::hypot(x - at.x, y - at.y) <= 3 ? in : out) += v;
      }
    return std::pair{out / std::max(in, 1e-12), peak};
  };
  ASSERT_TRUE(cam.lock(manual(100, 1.0 / 10000, 4)));
  auto wide = shoot("f4.tif");
  ASSERT_TRUE(cam.lock(manual(100, 1.0 / 500, 16)));  // about the same exposure: 20x the time for 1/16 the area
  auto narrow = shoot("f16.tif");
  ASSERT_TRUE(wide && narrow);
  const auto [s4, p4] = spread(wide->linear);
  const auto [s16, p16] = spread(narrow->linear);
  std::printf("spread 3..12 px / core: f/4 %.3f (peak %.3f), f/16 %.3f (peak %.3f)\n", s4, p4, s16, p16);
  EXPECT_LT(p4, 0.95) << "unclipped, or the spread means nothing";
  EXPECT_LT(p16, 0.95);
  EXPECT_GT(s16, 1.5 * s4) << "f/16 diffracts wider than f/4";

  // Noise, temporal (two frames, same settings: the scene cancels): ISO 6400 at 1/64 of the exposure has
  // the same signal from 64x fewer electrons, so ~8x the relative shot noise.
  auto temporal_noise = [&](int iso, double t) {
    EXPECT_TRUE(cam.lock(manual(iso, t, 8)));
    auto a = shoot("n1.tif"), b = shoot("n2.tif");
    EXPECT_TRUE(a && b);
    cv::Mat la, lb;
    cv::extractChannel(a->linear, la, 1);
    cv::extractChannel(b->linear, lb, 1);
    cv::Scalar m, sd;
    cv::meanStdDev(la - lb, m, sd, la < 0.5);
    return sd[0] / std::sqrt(2.0);
  };
  const double n100 = temporal_noise(100, 0.25), n6400 = temporal_noise(6400, 40.0 / 10000);
  std::printf("temporal noise: ISO 100 %.5f, ISO 6400 %.5f\n", n100, n6400);
  EXPECT_GT(n6400, 4 * n100);
}

TEST_F(PtpIp, DeviceBusyIsRetriedByTheCaptureSequence) {
  auto& cam = connect();
  sim_->set_faults(faults_with([](PtpIpFaults& f) { f.busy_ops = 2; }));
  auto f = shoot("busy.tif");
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_GE(cam.last_timings().busy_retries, 1);
  EXPECT_EQ(sim_->stats().busy_replies, 2);
}

TEST_F(PtpIp, BusyDuringLockIsRetryableAndNeverHalfApplied) {
  auto& cam = connect();
  for (int busy : {1, 2, 8}) {
    sim_->set_faults(faults_with([](PtpIpFaults& f) { f.busy_ops = 0; }));
    PtpIpFaults f;
    f.busy_ops = busy;
    sim_->set_faults(f);
    const int before = sim_->stats().busy_replies;
    auto r = cam.lock(manual(200 * busy, 0.01, 8));
    EXPECT_GT(sim_->stats().busy_replies, before) << "the fault happened";
    if (!r) {  // libgphoto2 passed DeviceBusy up (a retryable Busy), or let it pass and read-back caught it
      const bool busy_error = r.error().code == ErrorCode::Busy && r.error().retryable;
      const bool caught =
          r.error().code == ErrorCode::Protocol && r.error().message.find("did not keep") != std::string::npos;
      EXPECT_TRUE(busy_error || caught) << r.error().describe();
      sim_->set_faults(PtpIpFaults{});
      ASSERT_TRUE(cam.lock(manual(200 * busy, 0.01, 8)));
    }
    auto s = cam.settings();
    ASSERT_TRUE(s);
    EXPECT_EQ(s->iso, 200 * busy) << "busy " << busy;
  }
}

TEST_F(PtpIp, DroppedConnectionMidDownloadReconnectsAndRecovers) {
  auto& cam = connect();
  sim_->set_faults(faults_with([](PtpIpFaults& f) { f.drop_download_at = 1; }));
  auto f = shoot("drop.tif");
  ASSERT_TRUE(f) << f.error().describe();
  EXPECT_TRUE(cam.last_timings().reconnected) << "re-downloaded after a reconnect";
  EXPECT_EQ(sim_->stats().drops, 1);
  EXPECT_EQ(sim_->stats().sessions, 2);
  EXPECT_EQ(f->linear.cols, 320);
  auto again = shoot("after.tif");
  ASSERT_TRUE(again) << again.error().message;
}

TEST_F(PtpIp, SlowTransferCloseToTheTimeoutStillArrives) {
  auto& cam = connect();
  sim_->set_faults(faults_with([](PtpIpFaults& f) { f.slow_chunk_ms = 1500; }));
  const auto t = std::chrono::steady_clock::now();
  auto f = shoot("slow.tif");
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_GT(std::chrono::steady_clock::now() - t, std::chrono::milliseconds(1500));
  (void)cam;
}

TEST_F(PtpIp, ACaptureThatNeverCompletesTimesOutAndTheCameraStaysUsable) {
  auto& cam = connect();
  sim_->set_faults(faults_with([](PtpIpFaults& f) { f.stall_capture_at = 1; }));
  const auto t = std::chrono::steady_clock::now();
  auto f = shoot("stall.tif");
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, ErrorCode::Timeout) << f.error().describe();
  EXPECT_LT(std::chrono::steady_clock::now() - t, std::chrono::seconds(30));
  cam.close();
  auto reopened = cam.open();
  ASSERT_TRUE(reopened) << reopened.error().describe();
  auto again = shoot("after.tif");
  ASSERT_TRUE(again) << again.error().message;
}

TEST_F(PtpIp, APropertyThatSilentlyRefusesIsCaughtByReadBack) {
  auto& cam = connect();
  sim_->set_faults(faults_with([](PtpIpFaults& f) { f.stuck_property = "iso"; }));
  auto r = cam.lock(manual(800, 0.01, 8));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::Protocol);
  EXPECT_NE(r.error().message.find("did not keep"), std::string::npos) << r.error().message;
}

TEST(PtpIpFaults, SpecParsesAndRefusesUnknowns) {
  auto f = ptpip::parse_ptpip_faults("busy=3,drop-download@2,slow-ms=1000,stall-capture@1,stuck=f-number");
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->busy_ops, 3);
  EXPECT_EQ(f->drop_download_at, 2);
  EXPECT_EQ(f->slow_chunk_ms, 1000);
  EXPECT_EQ(f->stall_capture_at, 1);
  EXPECT_EQ(f->stuck_property, "f-number");
  EXPECT_FALSE(ptpip::parse_ptpip_faults("slow-ms=3000"));  // past libgphoto2's 2.5 s: not a slow camera, a dead one
  EXPECT_FALSE(ptpip::parse_ptpip_faults("stuck=zoom"));
  EXPECT_FALSE(ptpip::parse_ptpip_faults("explode"));
}

}  // namespace
}  // namespace flarerig
