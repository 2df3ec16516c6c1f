// The sensor calibration kind (issue #27 item 4): darks with the lens capped, flat pairs on the light
// panel up a ladder of exposures, at the night's locked settings; it must recover the sim sensor's own
// black level, read noise and gain (mocks/sim/sensor.cpp: DN = (e + noise) * ISO/100 / full_well, read
// noise 3 e-, full well 30000 e- at ISO 100) and find the hot pixels planted in it, on the sim rig and on
// the gphoto2 driver against the PTP/IP body, and be refused or resumed like every kind.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "daemon/catalog/queries.h"
#include "daemon/engine/kinds/sensor/sensor_analysis.h"
#include "daemon/engine/kinds/sensor/sensor_start.h"
#include "daemon/engine/kinds/sensor/sensor_store.h"
#include "drivers/gphoto2/gphoto2_camera.h"
#include "mocks/ptpip/ptpip_camera.h"
#include "mocks/sim/sim_camera.h"
#include "mocks/sim/sim_lens_operator.h"
#include "tests/unit/engine_rig.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

// Synthetic frames with a known sensor, read through the analysis' on-demand interface: a frame at mean m
// has temporal variance m / gain + read^2 above the black level; one hot pixel sits at white in every frame.
struct KnownSensor {
  double black = 0.01, read = 4e-4, gain = 7500;  // gain: electrons per image unit
  cv::Point hot{40, 30};
  cv::Mat frame(double mean, std::uint64_t seed) const {
    cv::Mat f(96, 128, CV_32FC1), n(96, 128, CV_32FC1);
    cv::RNG rng(seed);
    rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
    const double sigma = std::sqrt(mean / gain + read * read);
    f = black + mean + sigma * n;
    f.at<float>(hot) = 1.0f;
    return f;
  }
};

SensorFrames frames_of(const KnownSensor& k, std::vector<double> flat_means) {
  SensorFrames in;
  in.darks = 8;
  for (size_t j = 0; j < flat_means.size(); ++j) in.flat_shutter_s.push_back(0.01 * static_cast<double>(j + 1));
  in.dark = [k](int i) -> Result<cv::Mat> { return k.frame(0.0, 100 + static_cast<std::uint64_t>(i)); };
  in.flat = [k, flat_means](int rung, int which) -> Result<cv::Mat> {
    return k.frame(flat_means[static_cast<size_t>(rung)], 200 + static_cast<std::uint64_t>(2 * rung + which));
  };
  return in;
}

// Review of #27: one saturated hot pixel used to mark every flat clipped (the brightest pixel decided).
TEST(SensorAnalysis, AHotPixelAtWhiteDoesNotClipTheFlats) {
  const KnownSensor k;
  auto r = analyse_sensor_frames(frames_of(k, {0.05, 0.2, 0.5}));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(std::count_if(r->ptc.begin(), r->ptc.end(), [](const PtcPoint& p) { return p.used; }), 3);
  ASSERT_EQ(r->hot_pixels.size(), 1u);
  EXPECT_EQ(r->hot_pixels[0], k.hot);
  EXPECT_NEAR(r->read_noise, k.read, 0.05 * k.read);
  EXPECT_NEAR(r->gain_e_per_unit, k.gain, 0.08 * k.gain);
  EXPECT_GT(r->luminance_gain, 0);
}

// Darks whose black level was subtracted (clipped at zero) carry half their noise: refused, with what to do.
TEST(SensorAnalysis, DarksClippedAtZeroAreRefused) {
  KnownSensor k;
  k.black = 0.0;
  SensorFrames in = frames_of(k, {0.05, 0.2});
  in.dark = [k](int i) -> Result<cv::Mat> {
    cv::Mat f = k.frame(0.0, 100 + static_cast<std::uint64_t>(i));
    return cv::Mat(cv::max(f, 0.0));
  };
  auto r = analyse_sensor_frames(in);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("clipped at zero"), std::string::npos) << r.error().message;
}

// A frame that cannot be read ends the analysis with that frame's error (the kind then ends the run with
// it: resuming could never get past a lost file).
TEST(SensorAnalysis, AnUnreadableFrameIsTheAnalysisError) {
  const KnownSensor k;
  SensorFrames in = frames_of(k, {0.05, 0.2});
  in.flat = [](int rung, int) -> Result<cv::Mat> {
    return fail(ErrorCode::NotFound, "flat " + std::to_string(rung) + " is gone");
  };
  auto r = analyse_sensor_frames(in);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::NotFound);
}

struct TempRoot {
  fs::path path = fs::temp_directory_path() / ("flarerig-sensor-" + std::to_string(::getpid()) + "-" +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempRoot() { fs::remove_all(path); }
  ~TempRoot() { fs::remove_all(path); }
};

const std::vector<cv::Point> kHot = {{100, 100}, {200, 150}, {300, 220}, {257, 90}};

SensorPlan plan() {
  SensorPlan p;
  p.operator_name = "ana";
  p.darks = 8;
  p.ladder = {1.0 / 8, 1.0 / 4, 1.0 / 2, 1.0};
  return p;
}

// Confirms the two prompts and steps through the frames; returns the prompt kinds in the order seen.
std::vector<std::string> run(EngineCore& core) {
  std::vector<std::string> prompts;
  for (int i = 0; i < 200 && core.open(); ++i) {
    if (core.state() == EngineState::Running) {
      core.step();
      continue;
    }
    if (core.state() != EngineState::AwaitingOperator) break;
    prompts.push_back(core.status()["prompt"].value("kind", ""));
    if (!core.answer("confirm", nlohmann::json::object())) break;
  }
  return prompts;
}

struct Truth {
  double black, read_noise, e_per_unit;
};

void expect_truth(const nlohmann::json& r, const Truth& t, const char* where) {
  ASSERT_TRUE(r.is_object() && r.contains("gain_e_per_unit")) << r.dump();
  const double black = r["black_level"], sigma = r["read_noise"], gain = r["gain_e_per_unit"];
  std::printf(
      "%s: black %.6f (true %.6f), read noise %.3e (true %.3e, %+.2f %%), gain %.1f e-/unit (true %.1f, "
      "%+.2f %%), %.4f e-/DN16, read noise %.2f e-\n",
      where, black, t.black, sigma, t.read_noise, 100 * (sigma / t.read_noise - 1), gain, t.e_per_unit,
      100 * (gain / t.e_per_unit - 1), r["e_per_dn"].get<double>(), r["read_noise_e"].get<double>());
  EXPECT_NEAR(black, t.black, 2e-5) << where;
  EXPECT_NEAR(sigma / t.read_noise, 1.0, 0.03) << where << ": read noise within 3 %";
  EXPECT_NEAR(gain / t.e_per_unit, 1.0, 0.05) << where << ": gain within 5 %";
  EXPECT_NEAR(r["read_noise_e"].get<double>(), 3.0, 0.2) << where;
  std::set<std::pair<int, int>> found;
  for (const auto& p : r["hot_pixels"]) found.insert({p[0].get<int>(), p[1].get<int>()});
  std::set<std::pair<int, int>> planted;
  for (const auto& p : kHot) planted.insert({p.x, p.y});
  EXPECT_EQ(found, planted) << where << ": every planted hot pixel, and nothing else";
}

TEST(SensorKind, RunsToDoneOnTheSimRigAndRecoversTheSensorsTruth) {
  TempRoot root;
  EngineRig r(root.path, "");
  auto* camera = dynamic_cast<sim::SimCamera*>(r.rig().camera.get());
  ASSERT_NE(camera, nullptr);
  camera->sensor_model().black_level = 0.01;
  camera->sensor_model().hot_pixels = kHot;
  ASSERT_TRUE(start_sensor_calibration(r.core(), r.catalog(), r.rig(), plan()));
  EXPECT_EQ(r.status().value("mode", ""), "sensor");
  const auto prompts = run(r.core());
  EXPECT_EQ(prompts, (std::vector<std::string>{"cap_lens", "light_panel"}));
  ASSERT_EQ(r.state(), EngineState::Done) << r.status().dump();
  // The sim camera's defaults, locked by the engine: ISO 400 (4x gain), so 7500 e- at white.
  expect_truth(r.status()["result"], {0.01, 3.0 * 4 / 30000, 30000.0 / 4}, "sim rig");
  EXPECT_EQ(r.count("SELECT count(*) FROM sensor_frame WHERE kind = 'dark'"), 8);
  EXPECT_EQ(r.count("SELECT count(*) FROM capture WHERE kind = 'flat'"), 8);
  EXPECT_EQ(r.count("SELECT count(*) FROM sensor_calibration WHERE state = 'done' AND iso = 400"), 1);
  auto stored = sensor_calibration_for(r.catalog(), "flarerig SimCam", "SIM0001", 400);
  ASSERT_TRUE(stored && *stored) << "the static check finds it by camera and ISO";
  EXPECT_NEAR((*stored)->read_noise, 4e-4, 4e-4 * 0.03);
  auto other_iso = sensor_calibration_for(r.catalog(), "flarerig SimCam", "SIM0001", 800);
  ASSERT_TRUE(other_iso);
  EXPECT_FALSE(*other_iso) << "another ISO is another gain";
  // Not a capture session: `catalog sessions` leaves it out (review of #27: it was listed as one).
  auto sessions = query_sessions(r.catalog());
  ASSERT_TRUE(sessions);
  EXPECT_TRUE(sessions->rows.empty()) << sessions->rows.size() << " sessions listed";
}

TEST(SensorKind, AnOpenSensorCalibrationIsRestoredWhereItStood) {
  TempRoot root;
  {
    EngineRig r(root.path, "");
    ASSERT_TRUE(start_sensor_calibration(r.core(), r.catalog(), r.rig(), plan()));
    ASSERT_TRUE(r.core().answer("confirm", nlohmann::json::object()));
    for (int i = 0; i < 3; ++i) r.step();
    EXPECT_EQ(r.status()["cursor"]["frame"], 3);
  }
  EngineRig again(root.path, "");
  ASSERT_TRUE(again.restore());
  EXPECT_EQ(again.status().value("mode", ""), "sensor");
  EXPECT_EQ(again.status()["cursor"]["phase"], "darks");
  EXPECT_EQ(again.status()["cursor"]["frame"], 3);
  EXPECT_EQ(again.count("SELECT count(*) FROM event WHERE kind = 'sensor_restored'"), 1);
  run(again.core());
  EXPECT_EQ(again.state(), EngineState::Done);
  EXPECT_EQ(again.count("SELECT count(*) FROM sensor_frame"), 16);
}

TEST(SensorKind, OtherKindsAreRefusedWhileItIsOpenAndItsPlanIsChecked) {
  TempRoot root;
  EngineRig r(root.path, "");
  ASSERT_TRUE(start_sensor_calibration(r.core(), r.catalog(), r.rig(), plan()));
  SessionPlan capture;
  capture.operator_name = "ana";
  auto refused = r.start(capture);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("a sensor calibration is open"), std::string::npos) << refused.error().message;
  EXPECT_FALSE(r.retake()) << "a sensor calibration answers confirm only";
  EXPECT_FALSE(sensor_plan_from_json({{"darks", 1}}));
  EXPECT_FALSE(sensor_plan_from_json({{"ladder", {0.5}}}));
  auto ok = sensor_plan_from_json({{"darks", 4}, {"ladder", {0.25, 1.0}}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(sensor_plan_from_json(sensor_plan_to_json(*ok))->ladder, (std::vector<double>{0.25, 1.0}));
}

// The gphoto2 driver on the PTP/IP body: the body's sensor renders the sim world a sim lens operator
// caps and lights; ISO 100, 1 s (the body's shutter table holds 1/8 .. 1 s), so 30000 e- at white.
TEST(SensorKind, RunsEndToEndOnThePtpIpBody) {
  TempRoot root;
  fs::create_directories(root.path / "home");
  ::setenv("HOME", (root.path / "home").c_str(), 1);
  ptpip::PtpIpCameraOptions o;
  o.size = {480, 320};
  o.sensor.black_level = 0.01;
  o.sensor.hot_pixels = kHot;
  auto body = ptpip::PtpIpCamera::start(o);
  ASSERT_TRUE(body) << body.error().message;
  auto catalog = Catalog::open(root.path / "ds");
  ASSERT_TRUE(catalog) << catalog.error().message;
  Rig rig;
  auto camera = std::make_unique<GPhoto2Camera>((*body)->gphoto2_port());
  camera->set_capture_timeout(std::chrono::seconds(8));
  rig.camera = std::move(camera);
  optics::SceneOptions scene;
  scene.size = o.size;
  auto lens = std::make_unique<sim::SimLensOperator>((*body)->world(), scene);
  lens->panel_radiance = 0.6;  // 1 s at f/8, ISO 100: 0.6 of white at the top of the ladder
  rig.lens = std::move(lens);
  EngineCore core(*catalog);
  SensorPlan p = plan();
  p.requested.iso = 100;
  p.requested.shutter_s = 1.0;
  ASSERT_TRUE(start_sensor_calibration(core, *catalog, rig, p));
  run(core);
  ASSERT_EQ(core.state(), EngineState::Done) << core.status().dump();
  expect_truth(core.status()["result"], {0.01, 3.0 / 30000, 30000.0}, "PTP/IP body");
}

// The consumer (issue #27 item 4): a capture session on a camera with a sensor calibration at its ISO
// hands the calibration's luminance noise model to the static check; without one, the check measures.
TEST(SensorKind, ACaptureSessionChecksWithTheCamerasSensorCalibration) {
  TempRoot root;
  EngineRig r(root.path, "");
  auto* camera = dynamic_cast<sim::SimCamera*>(r.rig().camera.get());
  ASSERT_NE(camera, nullptr);
  camera->sensor_model().black_level = 0.01;
  SessionPlan capture;
  capture.operator_name = "ana";
  ASSERT_TRUE(r.start(capture));
  EXPECT_TRUE(r.status()["sensor_noise"].is_null()) << "no calibration yet: the check measures each frame";
  ASSERT_TRUE(r.abort("calibrate the sensor first"));
  ASSERT_TRUE(start_sensor_calibration(r.core(), r.catalog(), r.rig(), plan()));
  run(r.core());
  ASSERT_EQ(r.state(), EngineState::Done);
  const double lum_gain = r.status()["result"]["luminance_gain"];
  ASSERT_TRUE(r.start(capture));
  const auto noise = r.status()["sensor_noise"];
  ASSERT_TRUE(noise.is_object()) << r.status().dump();
  EXPECT_DOUBLE_EQ(noise["gain"].get<double>(), lum_gain);
  // Luminance of independent channels: the per-channel slope times sum(w^2) = 0.562 (Rec. 709).
  EXPECT_NEAR(lum_gain / (4.0 / 30000), 0.562, 0.03);
  ASSERT_TRUE(r.confirm({}));
  ASSERT_TRUE(r.confirm({}));
  r.drive();  // the GT
  ASSERT_TRUE(r.confirm({"oil", ""}));
  r.drive();  // the flare shots, checked with the calibration's noise
  EXPECT_GE(r.count("SELECT count(*) FROM pair"), 1);
}

}  // namespace
}  // namespace flarerig
