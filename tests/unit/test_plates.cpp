// Plate drivers against their firmware simulators over a real pty: the driver code and the line protocol
// that run here are the ones that run in the lab.
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/plate/grbl_codes.h"
#include "drivers/plate/grbl_plate.h"
#include "drivers/plate/grbl_replies.h"
#include "drivers/plate/psfp_plate.h"
#include "drivers/plate/psfp_replies.h"
#include "mocks/firmware/grbl_firmware.h"
#include "mocks/firmware/psfp_firmware.h"

namespace flarerig {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

GrblPlate::Options fast_grbl() {
  GrblPlate::Options o;
  o.reply_timeout = 600ms;
  o.poll_interval = 50ms;
  return o;
}

TEST(GrblPlate, BootsInAlarmRefusesToMoveUntilHomed) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open()) << "banner after the soft reset, settings read";
  EXPECT_EQ(plate.state(), "Alarm");
  auto refused = plate.move_to(10, 5);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::Alarm);
  EXPECT_NE(refused.error().message.find("home it first"), std::string::npos);
  ASSERT_TRUE(plate.home());
  EXPECT_EQ(plate.state(), "Idle");
  const auto* sent_home = "$H";
  auto rx = fw.received();
  EXPECT_NE(std::find(rx.begin(), rx.end(), sent_home), rx.end());
}

TEST(GrblPlate, MoveReturnsOnlyWhenIdleAtTheTarget) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  const auto t0 = Clock::now();
  ASSERT_TRUE(plate.move_to(20, 10));
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_GT(s, 0.5) << "22 mm at 40 mm/s: `ok` came at once, arrival much later";
  auto p = plate.position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x_mm, 20, 0.01);
  EXPECT_NEAR(p->y_mm, 10, 0.01);
  EXPECT_EQ(fw.state_name(), "Idle");
  auto rx = fw.received();
  EXPECT_GE(std::count(rx.begin(), rx.end(), "<0x3f>"), 3) << "arrival was polled with ?";
}

TEST(GrblPlate, LedIsTheSpindlePwm) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  ASSERT_TRUE(plate.set_source(0, 0.5));
  EXPECT_EQ(fw.spindle(), 500);
  ASSERT_TRUE(plate.set_source(-1, 0));
  EXPECT_EQ(fw.spindle(), 0);
  EXPECT_FALSE(plate.set_source(3, 0.5)) << "one source only";
  EXPECT_FALSE(plate.set_source(0, 1.5));
}

TEST(GrblPlate, TravelLimitsAndWorkCoordinates) {
  sim::GrblOptions o;
  o.wco_x = 5;
  o.wco_y = 2;
  sim::GrblFirmware fw(o);
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  auto outside = plate.move_to(500, 0);
  ASSERT_FALSE(outside);
  EXPECT_EQ(outside.error().code, ErrorCode::BadInput);
  EXPECT_NE(outside.error().message.find("travel"), std::string::npos);
  ASSERT_TRUE(plate.move_to(3, 4));
  auto p = plate.position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x_mm, 3, 0.01) << "work position = machine position - WCO";
  EXPECT_NEAR(p->y_mm, 4, 0.01);
}

TEST(GrblPlate, AlarmDuringAMoveIsAnErrorWithItsMeaning) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  std::thread later([&] {
    std::this_thread::sleep_for(150ms);
    fw.push_alarm(1);
  });
  auto r = plate.move_to(100, 50);
  later.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::Alarm);
  EXPECT_NE(r.error().message.find("hard limit"), std::string::npos);
}

TEST(GrblPlate, ResetMidMoveMeansPositionLost) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  std::thread later([&] {
    std::this_thread::sleep_for(150ms);
    fw.reset_mid_move();
  });
  auto r = plate.move_to(100, 50);
  later.join();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("home again"), std::string::npos) << r.error().message;
}

TEST(GrblPlate, LinkFaultsNoReplyGarbageSplitSlow) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  fw.inject({0, 2, 2, {}});  // garbage before and replies split across reads
  EXPECT_TRUE(plate.set_source(0, 0.2));
  EXPECT_TRUE(plate.set_source(0, 0.3));
  EXPECT_EQ(fw.spindle(), 300);
  fw.inject({1, 0, 0, {}});  // the next reply never comes
  auto lost = plate.set_source(0, 0.4);
  ASSERT_FALSE(lost);
  EXPECT_EQ(lost.error().code, ErrorCode::Timeout);
  EXPECT_TRUE(lost.error().retryable);
  fw.inject({0, 0, 0, 300us});  // a slow link still works
  EXPECT_TRUE(plate.set_source(0, 0.1));
  EXPECT_TRUE(plate.move_to(1, 1));
}

TEST(GrblPlate, StopIsHoldThenSoftReset) {
  sim::GrblFirmware fw;
  ASSERT_TRUE(fw.start());
  GrblPlate plate(fw.pty_path(), fast_grbl());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  ASSERT_TRUE(plate.stop());
  auto rx = fw.received();
  auto hold = std::find(rx.begin(), rx.end(), "<0x21>");
  ASSERT_NE(hold, rx.end());
  EXPECT_NE(std::find(hold, rx.end(), "<0x18>"), rx.end()) << "feed hold, then soft reset";
  EXPECT_EQ(plate.state(), "Alarm") << "after a reset with homing enabled the stage must be homed again";
}

TEST(GrblPlate, NotAGrblBoardIsAClearError) {
  sim::PsfpFirmware fw;  // a PSFP plate on the port instead
  ASSERT_TRUE(fw.start());
  GrblPlate::Options o = fast_grbl();
  o.banner_timeout = 500ms;
  GrblPlate plate(fw.pty_path(), o);
  auto r = plate.open();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("GRBL banner"), std::string::npos);
}

TEST(GrblCodes, EveryErrorAndAlarmHasAMeaning) {
  for (int e : {1, 2, 3, 9, 15, 20, 22, 33, 38}) EXPECT_NE(grbl_error_text(e), "unknown GRBL error") << e;
  for (int a = 1; a <= 10; ++a) EXPECT_NE(grbl_alarm_text(a), "unknown GRBL alarm") << a;
  EXPECT_EQ(grbl_error_text(99), "unknown GRBL error");
}

PsfpPlate::Options fast_psfp() {
  PsfpPlate::Options o;
  o.reply_timeout = 500ms;
  o.move_timeout = 5000ms;
  return o;
}

// The reply readers on their own (what GrblPlate acts on); fuzz/grbl_reply_fuzz.cpp feeds them any bytes.
TEST(GrblReplies, StatusReportStatePositionAndOffset) {
  auto r = parse_grbl_status("<Idle|MPos:1.000,2.500,0.000|FS:0,0|WCO:-0.5,0.25,0.000>");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, "Idle");
  ASSERT_TRUE(r->mpos);
  EXPECT_DOUBLE_EQ(r->mpos->x, 1.0);
  EXPECT_DOUBLE_EQ(r->mpos->y, 2.5);
  ASSERT_TRUE(r->wco);
  EXPECT_DOUBLE_EQ(r->wco->x, -0.5);
  auto hold = parse_grbl_status("<Hold:0|MPos:5,6,0|FS:0,0>");
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->state, "Hold");
  EXPECT_FALSE(hold->wco);
  EXPECT_FALSE(parse_grbl_status("<Idle|MPos:1.000,2.000,0.000|FS:0,0"));  // split line: not a report
  EXPECT_FALSE(parse_grbl_status(""));
  EXPECT_FALSE(parse_grbl_status("<>"));
}

TEST(GrblReplies, NonFiniteNumbersAndUnknownStatesAreNotAccepted) {
  EXPECT_FALSE(parse_grbl_status("<Bogus|MPos:1,2,0>"));
  EXPECT_FALSE(parse_grbl_status("<|MPos:1,2,0>"));
  auto nan = parse_grbl_status("<Idle|MPos:nan,0,0|WCO:inf,0,0>");
  ASSERT_TRUE(nan);  // the state is read; the position is not
  EXPECT_FALSE(nan->mpos);
  EXPECT_FALSE(nan->wco);
  EXPECT_FALSE(parse_grbl_status("<Run|MPos:1e999,0,0>")->mpos);
  EXPECT_FALSE(parse_grbl_setting("$110=nan"));  // would reach a static_cast<long> of NaN in move_to
  EXPECT_FALSE(parse_grbl_setting("$130=inf"));
  EXPECT_FALSE(parse_grbl_setting("$99999999999=1"));
  auto s = parse_grbl_setting("$0=10 (step pulse, usec)");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->key, 0);
  EXPECT_DOUBLE_EQ(s->value, 10);
}

TEST(GrblReplies, CodesAndBanner) {
  EXPECT_EQ(parse_grbl_error("error:9"), 9);
  EXPECT_EQ(parse_grbl_alarm("ALARM:1"), 1);
  EXPECT_EQ(parse_grbl_alarm("ALARM:99999999999999"), 0);  // unknown, not an overflowed atoi
  EXPECT_EQ(parse_grbl_error("error:-5"), 0);
  EXPECT_FALSE(parse_grbl_error("ok"));
  EXPECT_EQ(parse_grbl_banner("Grbl 1.1h ['$' for help]"), "Grbl 1.1h");
  EXPECT_FALSE(parse_grbl_banner("[MSG:Reset to continue]"));
}

TEST(PsfpReplies, LineKindsIdentityAndPosition) {
  EXPECT_EQ(classify_psfp_line("OK").kind, PsfpLineKind::Reply);
  EXPECT_EQ(classify_psfp_line("EVT RESET").kind, PsfpLineKind::Reset);
  EXPECT_EQ(classify_psfp_line("EVT MOVED").kind, PsfpLineKind::Event);
  EXPECT_EQ(classify_psfp_line("#~garbage").kind, PsfpLineKind::Noise);
  const PsfpLine err = classify_psfp_line("ERR 3 target outside travel");
  EXPECT_EQ(err.kind, PsfpLineKind::Error);
  EXPECT_EQ(err.err, 3);
  EXPECT_EQ(err.text, "3 target outside travel");
  EXPECT_EQ(classify_psfp_line("ERR 99999999999 x").err, 0);
  auto id = parse_psfp_id("PSFP 1 FRLED8 SN0042 16x12 2.5");
  ASSERT_TRUE(id);
  EXPECT_EQ(id->version, 1);
  EXPECT_EQ(id->model, "FRLED8");
  EXPECT_EQ(id->cols * id->rows, 192);
  EXPECT_DOUBLE_EQ(id->pitch_mm, 2.5);
  EXPECT_EQ(parse_psfp_id("PSFP 2 m s 1x1")->version, 2);  // read; the driver refuses it as Unsupported
  auto pos = parse_psfp_position("POS 30.000 20.000");
  ASSERT_TRUE(pos);
  EXPECT_DOUBLE_EQ(pos->x_mm, 30);
  EXPECT_DOUBLE_EQ(pos->y_mm, 20);
}

TEST(PsfpReplies, OverflowingGridsAndNonFiniteNumbersAreNotAccepted) {
  EXPECT_FALSE(parse_psfp_id("PSFP 1 m s 100000x100000 1"));  // cols * rows would overflow an int in set_source
  EXPECT_FALSE(parse_psfp_id("PSFP 1 m s 0x4 1"));
  EXPECT_FALSE(parse_psfp_id("PSFP 1 m s 4x4 nan"));
  EXPECT_FALSE(parse_psfp_id("PSFP 1 m s 4x4 -1"));
  EXPECT_FALSE(parse_psfp_id(" PSFP 1 m s 4x4 1"));  // not a reply line (fuzz-regressions/psfp_reply)
  EXPECT_FALSE(parse_psfp_position("POS nan 0"));    // would pass move_to's 0.01 mm check
  EXPECT_FALSE(parse_psfp_position("POS 1e999 0"));
  EXPECT_FALSE(parse_psfp_position("POS 1"));
}

TEST(PsfpPlate, IdentifiesItselfAndLightsLedsByIndex) {
  sim::PsfpFirmware fw;
  ASSERT_TRUE(fw.start());
  PsfpPlate plate(fw.pty_path(), fast_psfp());
  ASSERT_TRUE(plate.open());
  auto info = plate.info();
  ASSERT_TRUE(info);
  EXPECT_EQ(info->led_columns, 8);
  EXPECT_EQ(info->led_rows, 6);
  EXPECT_DOUBLE_EQ(info->led_pitch_mm, 10.0);
  EXPECT_EQ(info->serial, "PSFP0001");
  ASSERT_TRUE(plate.set_source(13, 1.0));
  EXPECT_EQ(fw.leds()[13], 4095);
  auto out = plate.set_source(48, 1.0);
  ASSERT_FALSE(out);
  EXPECT_NE(out.error().message.find("does not exist"), std::string::npos);
  ASSERT_TRUE(plate.set_source(-1, 0));
  EXPECT_EQ(fw.leds()[13], 0);
}

TEST(PsfpPlate, MoveAnswersWhenArrivedAndNeedsHoming) {
  sim::PsfpFirmware fw;
  ASSERT_TRUE(fw.start());
  PsfpPlate plate(fw.pty_path(), fast_psfp());
  ASSERT_TRUE(plate.open());
  auto not_homed = plate.move_to(10, 10);
  ASSERT_FALSE(not_homed);
  EXPECT_EQ(not_homed.error().code, ErrorCode::Alarm);
  EXPECT_NE(not_homed.error().message.find("HOME"), std::string::npos);
  ASSERT_TRUE(plate.home());
  ASSERT_TRUE(plate.move_to(30, 20));
  auto p = plate.position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x_mm, 30, 1e-3);
  EXPECT_NEAR(p->y_mm, 20, 1e-3);
  auto outside = plate.move_to(400, 0);
  ASSERT_FALSE(outside);
  EXPECT_EQ(outside.error().code, ErrorCode::BadInput);
}

TEST(PsfpPlate, FaultsStallResetEventsAndLineNoise) {
  sim::PsfpFirmware fw;
  ASSERT_TRUE(fw.start());
  PsfpPlate plate(fw.pty_path(), fast_psfp());
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  fw.push_event("TEMP 41C");  // unsolicited lines are skipped
  fw.inject({0, 1, 1, {}});
  EXPECT_TRUE(plate.set_source(2, 0.5));
  std::thread stall([&] {
    std::this_thread::sleep_for(100ms);
    fw.fault_motion(12);
  });
  auto r = plate.move_to(100, 80);
  stall.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::Alarm);
  EXPECT_NE(r.error().message.find("motion fault 12"), std::string::npos);
  ASSERT_TRUE(plate.home()) << "HOME clears the fault";
  std::thread reset([&] {
    std::this_thread::sleep_for(100ms);
    fw.reset_mid_move();
  });
  auto lost = plate.move_to(100, 80);
  reset.join();
  ASSERT_FALSE(lost);
  EXPECT_NE(lost.error().message.find("restarted"), std::string::npos);
  ASSERT_TRUE(plate.home());
  fw.inject({0, 0, 0, 400us});  // a slow link: every byte 0.4 ms
  ASSERT_TRUE(plate.move_to(5, 5));
  auto slow = plate.position();
  ASSERT_TRUE(slow);
  EXPECT_NEAR(slow->x_mm, 5, 1e-3);
  fw.inject({1, 0, 0, {}});
  auto silent = plate.position();
  ASSERT_FALSE(silent);
  EXPECT_EQ(silent.error().code, ErrorCode::Timeout);
}

}  // namespace
}  // namespace flarerig

#include "drivers/plate/usb_plate.h"
#include "drivers/plate/usb_plate_protocol.h"
#include "mocks/usb/fake_usb_plate.h"

namespace flarerig {
namespace {

struct UsbRig {
  std::shared_ptr<sim::FakeUsbPlateState> state = std::make_shared<sim::FakeUsbPlateState>();
  UsbPlate plate{[s = state]() -> Result<std::unique_ptr<UsbTransport>> {
                   return std::unique_ptr<UsbTransport>(std::make_unique<sim::FakeUsbPlate>(s));
                 },
                 UsbPlate::Options{std::chrono::milliseconds(200), std::chrono::milliseconds(5000),
                                   std::chrono::milliseconds(10)}};
};

TEST(UsbPlate, InfoLedsHomingAndMoves) {
  UsbRig rig;
  ASSERT_TRUE(rig.plate.open());
  auto info = rig.plate.info();
  ASSERT_TRUE(info);
  EXPECT_EQ(info->led_columns, 8);
  EXPECT_EQ(info->led_rows, 4);
  EXPECT_DOUBLE_EQ(info->led_pitch_mm, 12.5);
  EXPECT_EQ(info->serial, "FAKEUSB1");
  ASSERT_TRUE(rig.plate.set_source(5, 0.5));
  EXPECT_EQ(rig.state->leds[5], 2048);
  EXPECT_FALSE(rig.plate.set_source(32, 0.5));
  auto unhomed = rig.plate.move_to(10, 10);
  ASSERT_FALSE(unhomed);
  EXPECT_EQ(unhomed.error().code, ErrorCode::Alarm);
  ASSERT_TRUE(rig.plate.home());
  ASSERT_TRUE(rig.plate.move_to(25.5, 12.25));
  auto p = rig.plate.position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x_mm, 25.5, 1e-3);
  EXPECT_NEAR(p->y_mm, 12.25, 1e-3);
  EXPECT_GT(std::count(rig.state->requests.begin(), rig.state->requests.end(), usb_plate::kGetStatus), 3)
      << "arrival is polled";
  EXPECT_FALSE(rig.plate.move_to(500, 0)) << "outside the travel";
}

TEST(UsbPlate, UnplugTimeoutAndStallAreErrorsNotHangs) {
  UsbRig rig;
  ASSERT_TRUE(rig.plate.open());
  ASSERT_TRUE(rig.plate.home());
  rig.state->timeouts = 1;
  auto t = rig.plate.set_source(0, 1);
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().code, ErrorCode::Timeout);
  EXPECT_TRUE(t.error().retryable);
  {
    std::lock_guard lock(rig.state->mutex);
    rig.state->fault = 7;
  }
  auto stall = rig.plate.move_to(50, 50);
  ASSERT_FALSE(stall);
  EXPECT_EQ(stall.error().code, ErrorCode::Alarm);
  EXPECT_NE(stall.error().message.find("fault 7"), std::string::npos);
  ASSERT_TRUE(rig.plate.home());
  std::thread unplug([&] {
    std::this_thread::sleep_for(100ms);
    std::lock_guard lock(rig.state->mutex);
    rig.state->unplugged = true;
  });
  auto gone = rig.plate.move_to(100, 70);
  unplug.join();
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, ErrorCode::Disconnected);
  EXPECT_NE(gone.error().message.find("unplugged"), std::string::npos);
}

TEST(UsbPlate, NoDeviceOnTheBusIsNotFound) {
  auto plate = UsbPlate::for_device(0x1209, 0xf1a2, "");
  auto r = plate->open();
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error().code == ErrorCode::NotFound || r.error().code == ErrorCode::Io) << r.error().describe();
}

TEST(UsbPlate, LibusbCodesMapToProjectErrors) {
  EXPECT_EQ(translate_libusb_error(-4, "x").code, ErrorCode::Disconnected);
  EXPECT_EQ(translate_libusb_error(-7, "x").code, ErrorCode::Timeout);
  EXPECT_EQ(translate_libusb_error(-3, "x").code, ErrorCode::Claimed);
  EXPECT_NE(translate_libusb_error(-3, "x").message.find("udev"), std::string::npos);
  EXPECT_EQ(translate_libusb_error(-9, "x").code, ErrorCode::Protocol);
}

}  // namespace
}  // namespace flarerig

#include "daemon/analysis/light_sources.h"
#include "drivers/core/image_io.h"
#include "mocks/firmware/sim_plate.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig {
namespace {

TEST(SimPlate, APointSourceMovedByThePlateAppearsWhereTheStageCarriedIt) {
  sim::PlateOptics optics;
  auto coupled = sim::make_coupled_sim_plate(optics);
  ASSERT_TRUE(coupled);
  auto& plate = *coupled->plate;
  ASSERT_TRUE(plate.open());
  ASSERT_TRUE(plate.home());
  optics::SceneOptions scene;
  scene.size = {640, 480};
  scene.light_sources = 0;
  scene.brightness = 0.02;  // a dark lab
  auto world = std::make_shared<optics::SimWorld>(optics::make_night_scene(scene));
  sim::SimCameraOptions o;
  o.extra_sources = coupled->sources;
  sim::SimCamera cam(world, o);
  ASSERT_TRUE(cam.open());
  const auto dir = std::filesystem::temp_directory_path();
  auto brightest = [&](const char* name) {
    auto f = cam.capture(dir / name);
    EXPECT_TRUE(f);
    auto s = detect_light_sources(to_luminance(f->linear));
    std::filesystem::remove(dir / name);
    return s;
  };
  const auto dark = brightest("plate-dark.png");
  const double dark_peak = dark.empty() ? 0.0 : dark[0].peak;
  ASSERT_TRUE(plate.move_to(30, 20));
  ASSERT_TRUE(plate.set_source(0, 1.0));
  auto a = brightest("plate-a.png");
  ASSERT_FALSE(a.empty());
  EXPECT_GT(a[0].peak, 10 * dark_peak) << "the lit LED outshines the dark lab";
  EXPECT_NEAR(a[0].x_px, optics.origin_x_px + 30 * optics.px_per_mm, 0.5);
  EXPECT_NEAR(a[0].y_px, optics.origin_y_px + 20 * optics.px_per_mm, 0.5);
  ASSERT_TRUE(plate.move_to(50, 10));
  auto b = brightest("plate-b.png");
  ASSERT_FALSE(b.empty());
  EXPECT_NEAR(b[0].x_px - a[0].x_px, 20 * optics.px_per_mm, 0.5);
  EXPECT_NEAR(b[0].y_px - a[0].y_px, -10 * optics.px_per_mm, 0.5);
}

}  // namespace
}  // namespace flarerig
