// Every crash point, not a sample: for each point the code defines (kCrashPoints) and each time a small
// session passes it, a forked child runs the session and is SIGKILLed there; the test then restarts on
// the same dataset root (reconcile, restore) and finishes. Each planned shot must exist exactly once, no
// file may lack a row or a quarantine record, the catalogue must be intact and the session must end
// done, never aborted. Capture sessions (with a pause, a resume and a device fault on the way),
// calibration runs and multi-view sequences (on the sim slider, with a blurred take shot again). The
// capture session once more with the catalogue on a real PostgreSQL server (flarerigd --catalog): a
// SIGKILL there drops the connection and the server rolls the open transaction back.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "daemon/engine/reconcile.h"
#include "drivers/core/crash_point.h"
#include "tests/support/pg_server.h"
#include "daemon/engine/kinds/sensor/sensor_start.h"
#include "tests/unit/engine_rig.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

SessionPlan capture_plan() {
  SessionPlan p;
  p.operator_name = "crash";
  p.scenes = 1;
  p.degradations = 2;
  p.shots = 2;
  return p;
}

CalibrationPlan calibration_plan() {
  CalibrationPlan p;
  p.lens_state = "oil";
  p.grid_x = 2;
  p.grid_y = 1;
  p.span_x_mm = 30;  // two points 30 mm apart: the sim stage (40 mm/s) moves in under a second
  p.span_y_mm = 0;
  p.brackets_s = {1.0 / 10000, 1.0 / 100};
  p.settle_ms = 0;
  return p;
}

MultiviewPlan multiview_plan() {
  MultiviewPlan p;
  p.operator_name = "crash";
  p.views = 3;
  p.slider = "sim";
  p.step_mm = 40;
  return p;
}

SensorPlan sensor_plan() {
  SensorPlan p;
  p.operator_name = "crash";
  p.darks = 2;
  p.ladder = {0.5, 1.0};
  return p;
}

// A sensor calibration needs darks with the sensor's pedestal (clipped at zero they are refused): the sim
// camera's sensor gets one, as a real RAW's has.
void give_pedestal(EngineRig& r) {
  if (auto* cam = dynamic_cast<sim::SimCamera*>(r.rig().camera.get())) cam->sensor_model().black_level = 0.01;
}

enum class Kind { Capture, Calibration, Multiview, CaptureOnPostgres, Sensor };

// Answers every prompt the way an operator would, pausing once and resuming; resumes after faults.
// Returns the final state.
EngineState drive_to_end(EngineRig& r, Kind kind) {
  if (kind == Kind::CaptureOnPostgres) kind = Kind::Capture;
  const bool calibration = kind == Kind::Calibration;
  if (auto s = r.restore(); !s) ADD_FAILURE() << s.error().message;
  if (!r.core().open()) {
    // Killed after the session's last commit: it is done already. Killed before the start committed: start.
    if (r.count("SELECT count(*) FROM session") > 0)
      return r.count("SELECT count(*) FROM session WHERE status = 'done'") > 0 ? EngineState::Done
                                                                               : EngineState::Aborted;
    auto s = calibration               ? r.calibrate(calibration_plan())
             : kind == Kind::Multiview ? r.multiview(multiview_plan())
             : kind == Kind::Sensor    ? start_sensor_calibration(r.core(), r.catalog(), r.rig(), sensor_plan())
                                       : r.start(capture_plan());
    if (!s) ADD_FAILURE() << s.error().message;
  }
  bool paused_once = false;
  for (int i = 0; i < 400 && r.core().open(); ++i) {
    switch (r.state()) {
      case EngineState::Running:
        r.step();
        if (kind != Kind::Capture && !paused_once &&
            r.status()["cursor"].value(calibration            ? "slot"
                                       : kind == Kind::Sensor ? "frame"
                                                              : "view",
                                       0) == 1) {
          paused_once = true;
          (void)r.pause(true);
        }
        continue;
      case EngineState::Suspended:
      case EngineState::Paused:
        (void)r.resume();
        continue;
      case EngineState::AwaitingOperator:
        break;
      default:
        continue;
    }
    const auto st = r.status();
    const std::string prompt = st["prompt"].value("kind", "");
    if (prompt == "degrade" && !paused_once) {
      paused_once = true;
      (void)r.pause(true);
      continue;
    }
    if (prompt == "degrade")
      (void)r.confirm({st["cursor"].value("degradation", 0) == 0 ? "oil" : "dust", "crash test"});
    else if (prompt == "rejected" || prompt == "undetermined" || prompt == "blurred")
      (void)r.retake();
    else
      (void)r.confirm({});
  }
  return r.state();
}

int files_under(const fs::path& dir) {
  int n = 0;
  if (fs::exists(dir))
    for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

class EveryCrashPoint : public ::testing::TestWithParam<Kind> {};

TEST_P(EveryCrashPoint, KilledAnywhereTheSessionStillFinishes) {
  const bool on_postgres = GetParam() == Kind::CaptureOnPostgres;
  const Kind kind = on_postgres ? Kind::Capture : GetParam();
  const bool calibration = kind == Kind::Calibration;
  const bool sensor = kind == Kind::Sensor;
  const char* faults = kind == Kind::Capture ? "disconnect@3" : kind == Kind::Multiview ? "blur@2" : "";
  const fs::path base = fs::temp_directory_path() / ("flarerig-crash-" + std::to_string(::getpid()) +
                                                     (calibration               ? "-cal"
                                                      : kind == Kind::Multiview ? "-mv"
                                                      : on_postgres             ? "-pg"
                                                      : sensor                  ? "-sensor"
                                                                                : "-cap"));
  // Each dataset root a rig of its own on the one server (registered by its root on first open).
  std::optional<test::PgServer> server;
  std::string url;
  if (on_postgres) {
    auto s = test::PgServer::start();
    ASSERT_TRUE(s) << s.error().message;
    server.emplace(std::move(*s));
    auto u = server->create_database("crash");
    ASSERT_TRUE(u) << u.error().message;
    url = *u;
  }
  int survived = 0, runs = 0;
  for (const char* point : kCrashPoints) {
    for (int n = 1; n < 100; ++n) {
      const fs::path root = base / (std::string(point) + "-" + std::to_string(n));
      fs::remove_all(root);
      const pid_t child = ::fork();
      ASSERT_GE(child, 0);
      if (child == 0) {
        arm_crash_point(point, n);
        EngineRig r(CatalogLocation{root, url}, faults, calibration, 0, sensor);
        if (sensor) give_pedestal(r);
        (void)reconcile_dataset(r.catalog());
        std::_Exit(drive_to_end(r, kind) == EngineState::Done ? 0 : 3);
      }
      int status = 0;
      ::waitpid(child, &status, 0);
      if (WIFEXITED(status)) {
        EXPECT_EQ(WEXITSTATUS(status), 0) << "an uninterrupted session must finish";
        fs::remove_all(root);
        break;  // the session passes `point` fewer than n times: every pass has been killed
      }
      ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << point << ":" << n;
      ++runs;
      {
        // A sensor calibration's pairs need noise that differs from frame to frame after the restart too.
        EngineRig r(CatalogLocation{root, url}, "", calibration, 0, sensor);
        if (sensor) give_pedestal(r);
        auto report = reconcile_dataset(r.catalog());
        ASSERT_TRUE(report) << report.error().message;
        const EngineState end = drive_to_end(r, kind);
        const std::string at = std::string(point) + ":" + std::to_string(n);
        bool ok = end == EngineState::Done;
        EXPECT_EQ(end, EngineState::Done) << at;
        EXPECT_EQ(r.count("SELECT count(*) FROM session WHERE status = 'done'"), 1) << at;
        EXPECT_EQ(r.count("SELECT count(*) FROM event WHERE kind = 'aborted'"), 0) << at;
        if (!on_postgres)
          EXPECT_EQ(
              r.count("SELECT count(*) FROM (SELECT 1 FROM pragma_integrity_check WHERE integrity_check <> 'ok')"), 0)
              << at;
        if (calibration) {
          ok = ok && r.count("SELECT count(*) FROM calibration_frame") == 6 &&
               r.count("SELECT count(DISTINCT point_id || ':' || exposure_idx) FROM calibration_frame") == 6 &&
               r.count("SELECT count(*) FROM calibration_point WHERE log_ncc IS NOT NULL") == 2 &&
               files_under(root / "calibrations") ==
                   6 + 4;  // 6 frames + similarity.json, heatmap, field curve, contact sheet
          EXPECT_EQ(r.count("SELECT count(*) FROM calibration_frame"), 6) << at;
          EXPECT_EQ(r.count("SELECT count(DISTINCT point_id || ':' || exposure_idx) FROM calibration_frame"), 6) << at;
          EXPECT_EQ(r.count("SELECT count(*) FROM calibration_point WHERE log_ncc IS NOT NULL"), 2) << at;
        } else if (sensor) {
          const auto frames = r.count("SELECT count(*) FROM sensor_frame");
          const auto distinct = r.count("SELECT count(DISTINCT kind || ':' || idx) FROM sensor_frame");
          const auto result =
              r.count("SELECT count(*) FROM sensor_calibration WHERE state = 'done' AND gain_e_per_unit > 0");
          ok = ok && frames == 6 && distinct == 6 && result == 1 &&
               files_under(root / "calibrations") == r.count("SELECT count(*) FROM capture");
          EXPECT_EQ(frames, 6) << at << ": 2 darks and 2 flat pairs, each exactly once";
          EXPECT_EQ(distinct, 6) << at;
          EXPECT_EQ(result, 1) << at << ": the result is stored with the last step";
          EXPECT_EQ(files_under(root / "calibrations"), r.count("SELECT count(*) FROM capture"))
              << at << ": every file has its row";
        } else if (kind == Kind::Multiview) {
          const auto views = r.count("SELECT count(*) FROM view_capture WHERE accepted = 1");
          const auto distinct = r.count("SELECT count(DISTINCT view_idx) FROM view_capture WHERE accepted = 1");
          const auto analysed = r.count(
              "SELECT count(*) FROM ghost_analysis g JOIN view_capture v ON v.capture_id = g.capture_id WHERE "
              "v.accepted = 1");
          ok = ok && views == 3 && distinct == 3 && analysed == 3 &&
               r.count("SELECT count(*) FROM view_sequence WHERE reference_capture_id IS NOT NULL") == 1 &&
               files_under(root / "sessions") == r.count("SELECT count(*) FROM capture");
          EXPECT_EQ(views, 3) << at << ": each view accepted exactly once";
          EXPECT_EQ(distinct, 3) << at;
          EXPECT_EQ(analysed, 3) << at << ": every accepted view has its ghost analysis";
          EXPECT_EQ(files_under(root / "sessions"), r.count("SELECT count(*) FROM capture"))
              << at << ": every file has its row";
        } else {
          const auto planned = r.count(
              "SELECT count(*) FROM (SELECT DISTINCT degradation_id, seq FROM capture WHERE kind = 'flare' AND status "
              "= 'ok') AS planned");
          const auto ok_flares = r.count("SELECT count(*) FROM capture WHERE kind = 'flare' AND status = 'ok'");
          ok = ok && planned == 4 && ok_flares == 4 && r.count("SELECT count(*) FROM capture WHERE kind = 'gt'") == 1 &&
               files_under(root / "sessions") == r.count("SELECT count(*) FROM capture");
          EXPECT_EQ(planned, 4) << at;
          EXPECT_EQ(ok_flares, 4) << at << ": each planned shot exactly once";
          EXPECT_EQ(r.count("SELECT count(*) FROM capture WHERE kind = 'gt'"), 1) << at;
          EXPECT_EQ(files_under(root / "sessions"), r.count("SELECT count(*) FROM capture"))
              << at << ": every file has its row";
        }
        // A file the crash left without a row is in quarantine/, with its event.
        const int quarantined = files_under(root / "quarantine");
        ok = ok && quarantined == r.count("SELECT count(*) FROM event WHERE kind = 'quarantined'");
        EXPECT_EQ(quarantined, r.count("SELECT count(*) FROM event WHERE kind = 'quarantined'")) << at;
        survived += ok ? 1 : 0;
      }
      fs::remove_all(root);
    }
  }
  fs::remove_all(base);
  std::printf("%s: %d/%d crash points survived (%zu points, every pass)\n",
              calibration               ? "calibration run"
              : kind == Kind::Multiview ? "multiview sequence"
              : on_postgres             ? "capture session on PostgreSQL"
              : sensor                  ? "sensor calibration"
                                        : "capture session",
              survived, runs, kCrashPoints.size());
  EXPECT_EQ(survived, runs);
  EXPECT_GT(runs, 20) << "the sessions pass the crash points many times";
}

INSTANTIATE_TEST_SUITE_P(Kinds, EveryCrashPoint,
                         ::testing::Values(Kind::Capture, Kind::Calibration, Kind::Multiview, Kind::CaptureOnPostgres,
                                           Kind::Sensor),
                         [](const auto& param_info) {
                           switch (param_info.param) {
                             case Kind::Calibration:
                               return std::string("Calibration");
                             case Kind::Multiview:
                               return std::string("Multiview");
                             case Kind::CaptureOnPostgres:
                               return std::string("CaptureOnPostgres");
                             case Kind::Sensor:
                               return std::string("Sensor");
                             default:
                               return std::string("Capture");
                           }
                         });

}  // namespace
}  // namespace flarerig
