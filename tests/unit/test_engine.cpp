// Capture engine on the sim rig: every transition, the illegal ones, faults, pause, restore after a restart.
#include <algorithm>
#include <filesystem>
#include <optional>
#include <fstream>

#include <gtest/gtest.h>

#include "daemon/catalog/progress.h"
#include "daemon/engine/reconcile.h"
#include "tests/support/pg_server.h"
#include "tests/unit/engine_rig.h"

namespace flarerig {
namespace {

using Rig = EngineRig;

enum class Engine { Sqlite, Postgres };

// Every engine test on both catalogue engines: catalog.sqlite in the root, and the rig's catalogue on a
// real PostgreSQL server (flarerigd --catalog; a database of its own per test).
class EngineTest : public ::testing::TestWithParam<Engine> {
 protected:
  static void TearDownTestSuite() { server_.reset(); }
  void SetUp() override {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '-');
    root_ = std::filesystem::temp_directory_path() / ("flarerig-engine-" + std::to_string(::getpid()) + "-" + name);
    std::filesystem::remove_all(root_);
    if (pg()) {
      if (!server_) {
        auto s = test::PgServer::start();
        ASSERT_TRUE(s) << s.error().message;
        server_.emplace(std::move(*s));
      }
      static int databases = 0;
      auto url = server_->create_database("engine_" + std::to_string(++databases));
      ASSERT_TRUE(url) << url.error().message;
      url_ = *url;
    }
  }
  bool pg() const { return GetParam() == Engine::Postgres; }
  CatalogLocation where() const { return {root_, url_}; }
  void TearDown() override { std::filesystem::remove_all(root_); }
  SessionPlan plan(int scenes = 1, int degradations = 2, int shots = 2) {
    SessionPlan p;
    p.operator_name = "ana";
    p.scenes = scenes;
    p.degradations = degradations;
    p.shots = shots;
    return p;
  }
  std::filesystem::path root_;
  std::string url_;
  static inline std::optional<test::PgServer> server_;
};

INSTANTIATE_TEST_SUITE_P(Engines, EngineTest, ::testing::Values(Engine::Sqlite, Engine::Postgres),
                         [](const auto& info) { return info.param == Engine::Sqlite ? "Sqlite" : "Postgres"; });

TEST_P(EngineTest, WholeSessionFollowsTheProtocol) {
  Rig rig(where(), "");
  auto& e = rig;
  EXPECT_EQ(e.state(), EngineState::Idle);
  ASSERT_TRUE(e.start(plan(2, 2, 2)));
  for (int scene = 0; scene < 2; ++scene) {
    EXPECT_EQ(rig.prompt_kind(), "clean");
    ASSERT_TRUE(e.confirm({}));
    EXPECT_EQ(rig.prompt_kind(), "position");
    ASSERT_TRUE(e.confirm({}));
    EXPECT_EQ(e.state(), EngineState::Running);
    rig.drive();
    for (const char* kind : {"oil", "dust"}) {
      EXPECT_EQ(rig.prompt_kind(), "degrade");
      ASSERT_TRUE(e.confirm({kind, std::string("a thumb of ") + kind}));
      rig.drive();
    }
  }
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'gt'"), 2);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 8);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 8);
  EXPECT_EQ(rig.count("SELECT count(*) FROM degradation WHERE description LIKE 'a thumb of %'"), 4);
  EXPECT_EQ(rig.count("SELECT count(*) FROM session WHERE status = 'done' AND ended_at IS NOT NULL"), 1);
  EXPECT_EQ(rig.count("SELECT count(*) FROM session_progress WHERE state = 'done'"), 1);
  // Every pair joins a flare shot to the GT of its own scene.
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair p JOIN capture g ON g.id = p.gt_capture_id JOIN capture f ON f.id = "
                      "p.flare_capture_id "
                      "WHERE g.scene_id = f.scene_id AND g.kind = 'gt'"),
            8);
}

TEST_P(EngineTest, IllegalTransitionsAreErrorsAndChangeNothing) {
  Rig rig(where(), "");
  auto& e = rig;
  EXPECT_FALSE(e.confirm({}));
  EXPECT_FALSE(e.resume());
  EXPECT_FALSE(e.pause(true));
  EXPECT_FALSE(e.abort("x"));
  ASSERT_TRUE(e.start(plan()));
  auto again = e.start(plan());
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("is open"), std::string::npos);
  EXPECT_FALSE(e.retake()) << "nothing was rejected";
  EXPECT_FALSE(e.skip());
  EXPECT_FALSE(e.regt());
  ASSERT_TRUE(e.confirm({}));
  ASSERT_TRUE(e.confirm({}));
  auto running = e.confirm({});
  ASSERT_FALSE(running) << "confirm while running";
  EXPECT_NE(running.error().message.find("running"), std::string::npos);
  EXPECT_FALSE(e.resume()) << "resume while running";
  rig.drive();
  auto no_kind = e.confirm({});
  ASSERT_FALSE(no_kind);
  EXPECT_NE(no_kind.error().message.find("degradation kind"), std::string::npos);
  EXPECT_FALSE(e.confirm({"butter", ""}));
  EXPECT_EQ(rig.prompt_kind(), "degrade");
  EXPECT_EQ(rig.count("SELECT count(*) FROM degradation"), 0);
}

TEST_P(EngineTest, BumpedShotIsRejectedThenRetakeOrNewGt) {
  Rig rig(where(), "bump@3");  // capture 1 = GT, 2 = first flare, 3 = second flare: the tripod moved
  auto& e = rig;
  ASSERT_TRUE(e.start(plan(1, 1, 3)));
  rig.shoot_gt();
  ASSERT_TRUE(e.confirm({"oil", ""}));
  rig.drive();
  ASSERT_EQ(e.state(), EngineState::AwaitingOperator);
  ASSERT_EQ(rig.prompt_kind(), "rejected");
  EXPECT_NE(e.status()["prompt"]["text"].get<std::string>().find("camera moved"), std::string::npos);
  EXPECT_FALSE(e.confirm({})) << "a rejected shot needs retake, skip or regt";
  ASSERT_TRUE(e.retake());
  rig.drive();
  EXPECT_EQ(rig.prompt_kind(), "rejected") << "the bump is permanent: a retake is still moved";
  // The same motion measured again: the prompt says the camera really moved and puts regt first.
  EXPECT_NE(e.status()["prompt"]["text"].get<std::string>().find("really moved"), std::string::npos);
  EXPECT_EQ(e.status()["prompt"]["options"][0], "regt");
  ASSERT_TRUE(e.regt());
  EXPECT_EQ(rig.prompt_kind(), "clean");
  rig.shoot_gt();
  EXPECT_EQ(rig.prompt_kind(), "degrade") << "re-apply the same degradation";
  ASSERT_TRUE(e.confirm({}));  // kind is known from the degradation row
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'gt'"), 2);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE verdict = 'rejected'"), 2);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 3);
  // Pipelined: shot 3 was captured while shot 2 was checked; each time shot 2 was rejected, that capture
  // of shot 3 was kept as rejected (never paired) and shot 3 was taken again under the next take.
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare' AND status = 'rejected'"), 4);
  EXPECT_EQ(rig.count("SELECT count(*) FROM event WHERE kind = 'shot_invalidated'"), 2);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare' AND seq = 2 AND take = 3 AND status = 'ok'"),
            1);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture c WHERE kind = 'flare' AND status = 'ok' AND NOT EXISTS "
                      "(SELECT 1 FROM pair p WHERE p.flare_capture_id = c.id)"),
            0)
      << "no shot is silently accepted";
  // Shots after the new GT pair with it; the first shot still pairs with the first GT.
  EXPECT_EQ(rig.count("SELECT count(DISTINCT gt_capture_id) FROM pair WHERE verdict = 'accepted'"), 2);
  EXPECT_EQ(rig.count("SELECT count(*) FROM degradation"), 1);
}

TEST_P(EngineTest, SkipGoesOnWithoutTheShot) {
  Rig rig(where(), "object@2");
  auto& e = rig;
  ASSERT_TRUE(e.start(plan(1, 1, 2)));
  rig.shoot_gt();
  ASSERT_TRUE(e.confirm({"dust", ""}));
  rig.drive();
  ASSERT_EQ(rig.prompt_kind(), "rejected");
  EXPECT_NE(e.status()["prompt"]["text"].get<std::string>().find("scene changed"), std::string::npos);
  ASSERT_TRUE(e.skip());
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 1);
  // The rejected shot, and shot 2's first take (captured while shot 1 was checked, never paired).
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE status = 'rejected'"), 2);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE seq = 1 AND take = 2 AND status = 'ok'"), 1);
}

TEST_P(EngineTest, DisconnectSuspendsAndResumeRetriesTheSameShot) {
  Rig rig(where(), "disconnect@2");
  auto& e = rig;
  ASSERT_TRUE(e.start(plan(1, 1, 2)));
  rig.shoot_gt();
  ASSERT_TRUE(e.confirm({"oil", ""}));
  rig.drive();
  ASSERT_EQ(e.state(), EngineState::Suspended);
  EXPECT_EQ(rig.prompt_kind(), "fault");
  EXPECT_NE(e.status()["fault"].get<std::string>().find("disconnected"), std::string::npos);
  EXPECT_FALSE(e.confirm({}));
  ASSERT_TRUE(e.resume());
  EXPECT_EQ(e.state(), EngineState::Running);
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 2) << "no lost and no duplicated shot";
  EXPECT_EQ(rig.count("SELECT count(*) FROM event WHERE kind = 'suspended'"), 1);
}

TEST_P(EngineTest, DeferredPauseWaitsForTheSeriesImmediatePauseDoesNot) {
  Rig rig(where(), "");
  auto& e = rig;
  ASSERT_TRUE(e.start(plan(1, 2, 3)));
  rig.shoot_gt();
  ASSERT_TRUE(e.confirm({"oil", ""}));
  e.step();  // one of three shots
  ASSERT_TRUE(e.pause(false));
  EXPECT_EQ(e.state(), EngineState::Running) << "deferred: the series goes on";
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Paused);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 3);
  ASSERT_TRUE(e.resume());
  EXPECT_EQ(rig.prompt_kind(), "degrade");
  ASSERT_TRUE(e.confirm({"dust", ""}));
  e.step();
  ASSERT_TRUE(e.pause(true));
  EXPECT_EQ(e.state(), EngineState::Paused);
  EXPECT_FALSE(e.wants_work());
  ASSERT_TRUE(e.resume());
  EXPECT_EQ(e.state(), EngineState::Running);
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 6);
}

TEST_P(EngineTest, AbortKeepsEveryShotAndTheReason) {
  Rig rig(where(), "");
  auto& e = rig;
  ASSERT_TRUE(e.start(plan(2, 1, 2)));
  rig.shoot_gt();
  ASSERT_TRUE(e.abort("rain"));
  EXPECT_EQ(e.state(), EngineState::Aborted);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture"), 1);
  EXPECT_EQ(rig.count("SELECT count(*) FROM session WHERE status = 'aborted' AND abort_reason = 'rain'"), 1);
  ASSERT_TRUE(e.start(plan())) << "a new session may start after an abort";
}

TEST_P(EngineTest, RestartResumesExactlyWhereTheSessionWas) {
  {
    Rig rig(where(), "");
    auto& e = rig;
    ASSERT_TRUE(e.start(plan(1, 2, 2)));
    ASSERT_TRUE(e.confirm({}));
    ASSERT_TRUE(e.confirm({}));
    rig.drive();
    ASSERT_TRUE(e.confirm({"oil", ""}));
    e.step();  // one flare shot of two, then the "daemon" goes away
  }
  Rig rig(where(), "");
  auto report = reconcile_dataset(rig.catalog());
  ASSERT_TRUE(report);
  EXPECT_TRUE(report->quarantined.empty());
  auto& e = rig;
  ASSERT_TRUE(e.restore());
  EXPECT_EQ(e.state(), EngineState::Running);
  EXPECT_EQ(e.status()["cursor"]["shot"], 1);
  rig.drive();
  ASSERT_TRUE(e.confirm({"dust", ""}));
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 4);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 4);
}

TEST_P(EngineTest, ReconcileQuarantinesOrphansAndFlagsMissingFiles) {
  Rig rig(where(), "");
  auto& e = rig;
  ASSERT_TRUE(e.start(plan(1, 1, 1)));
  rig.shoot_gt();
  const auto dir = root_ / "sessions/s0001/scene-01";
  { std::ofstream(dir / "flare-d01-oil-01.png") << "orphan"; }   // renamed, never committed
  { std::ofstream(dir / ".flare-d01-oil-02.png.part") << "x"; }  // a download cut short
  std::filesystem::remove(dir / "gt-01.png");
  auto report = reconcile_dataset(rig.catalog());
  ASSERT_TRUE(report) << report.error().message;
  EXPECT_EQ(report->quarantined.size(), 2u);
  EXPECT_EQ(report->missing, std::vector<std::string>{"sessions/s0001/scene-01/gt-01.png"});
  EXPECT_FALSE(std::filesystem::exists(dir / "flare-d01-oil-01.png"));
  EXPECT_TRUE(std::filesystem::exists(root_ / report->quarantine_dir / "sessions/s0001/scene-01/flare-d01-oil-01.png"));
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE status = 'missing'"), 1);
  EXPECT_EQ(rig.count("SELECT count(*) FROM event WHERE kind = 'quarantined'"), 2);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

TEST_P(EngineTest, ClosingGtChecksTheSceneStayedTheSame) {
  Rig rig(where(), "object@4");  // the closing GT (capture 4) has a car in it: the scene changed
  auto& e = rig;
  SessionPlan p = plan(1, 1, 2);
  p.closing_gt = true;
  ASSERT_TRUE(e.start(p));
  rig.shoot_gt();
  ASSERT_TRUE(e.confirm({"oil", ""}));
  rig.drive();
  EXPECT_EQ(rig.prompt_kind(), "closing_clean");
  ASSERT_TRUE(e.confirm({}));
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(
      rig.count("SELECT count(*) FROM capture WHERE kind = 'gt' AND status = 'rejected' AND path LIKE '%gt-closing%'"),
      1);
  EXPECT_EQ(rig.count(pg() ? "SELECT count(*) FROM event WHERE kind = 'closing_gt' AND (payload::json ->> "
                             "'scene_unchanged') IN ('false', '0')"
                           : "SELECT count(*) FROM event WHERE kind = 'closing_gt' AND json_extract(payload, "
                             "'$.scene_unchanged') = 0"),
            1);
}

TEST_P(EngineTest, PausedAndSuspendedSurviveARestart) {
  {
    Rig rig(where(), "disconnect@2");
    auto& e = rig;
    ASSERT_TRUE(e.start(plan(1, 1, 2)));
    ASSERT_TRUE(e.confirm({}));
    ASSERT_TRUE(e.confirm({}));
    rig.drive();
    ASSERT_TRUE(e.confirm({"oil", ""}));
    rig.drive();
    ASSERT_EQ(e.state(), EngineState::Suspended);
  }
  {
    Rig rig(where(), "");
    auto& e = rig;
    ASSERT_TRUE(e.restore());
    EXPECT_EQ(e.state(), EngineState::Suspended) << "a restart does not pretend the fault cleared";
    EXPECT_NE(e.status()["fault"].get<std::string>().find("disconnected"), std::string::npos)
        << "and keeps its reason (#16.2)";
    ASSERT_TRUE(e.resume());
    ASSERT_TRUE(e.pause(true));
  }
  Rig rig(where(), "");
  auto& e = rig;
  ASSERT_TRUE(e.restore());
  EXPECT_EQ(e.state(), EngineState::Paused);
  ASSERT_TRUE(e.resume());
  EXPECT_EQ(e.state(), EngineState::Running);
  rig.drive();
  EXPECT_EQ(e.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 2);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// A session left open by the previous version (plan and cursor without "version", settings stored in
// full as "settings", none of the cursor fields added since) resumes and finishes under this one.
TEST_P(EngineTest, ASessionWrittenByThePreviousFormatResumes) {
  {
    Rig rig(where(), "");
    ASSERT_TRUE(rig.start(plan(1, 2, 2)));
    rig.shoot_gt();
    ASSERT_TRUE(rig.confirm({"oil", ""}));
    rig.step();  // one flare shot of two
    const auto cursor = rig.status()["cursor"];
    const nlohmann::json v1_cursor = {{"phase", "shoot"},
                                      {"scene", 0},
                                      {"gt_shot", 1},
                                      {"degradation", 0},
                                      {"shot", 1},
                                      {"take", 1},
                                      {"gt_take", 1},
                                      {"scene_id", cursor["scene_id"]},
                                      {"gt_capture_id", cursor["gt_capture_id"]},
                                      {"degradation_id", cursor["degradation_id"]},
                                      {"degradation_kind", "oil"},
                                      {"awaiting_decision", false},
                                      {"rejected_reason", ""}};
    // Version 1 wrote the plan without a version and the locked settings, every field, as "settings".
    nlohmann::json v1_plan = rig.status()["plan"];
    v1_plan["settings"] = v1_plan["locked_settings"];
    v1_plan.erase("locked_settings");
    v1_plan.erase("version");
    auto& db = rig.catalog().db();
    auto up = db.prepare("UPDATE session_progress SET cursor_json = ?1, state = 'running'");
    ASSERT_TRUE(up);
    up->bind(1, v1_cursor.dump());
    ASSERT_TRUE(up->run());
    auto plan_up = db.prepare("UPDATE session SET plan_json = ?1");
    ASSERT_TRUE(plan_up);
    plan_up->bind(1, v1_plan.dump());
    ASSERT_TRUE(plan_up->run());
  }
  Rig rig(where(), "");
  ASSERT_TRUE(rig.restore());
  EXPECT_EQ(rig.state(), EngineState::Running);
  EXPECT_EQ(rig.status()["cursor"]["version"], kCursorVersion) << "read as v1, written back as the current version";
  EXPECT_EQ(rig.status()["cursor"]["same_motion_rejects"], 0) << "a field v1 did not have takes its default";
  rig.drive();
  ASSERT_EQ(rig.prompt_kind(), "degrade");
  ASSERT_TRUE(rig.confirm({"dust", ""}));
  rig.drive();
  EXPECT_EQ(rig.state(), EngineState::Done);
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare' AND status = 'ok'"), 4);
  EXPECT_EQ(rig.count(pg() ? "SELECT count(*) FROM session_progress WHERE (cursor_json::json ->> 'version')::int = 2"
                           : "SELECT count(*) FROM session_progress WHERE json_extract(cursor_json, '$.version') = 2"),
            1);
}

// Explicit settings lock only what was asked; the rest stays what the camera is set to (#12.1).
TEST_P(EngineTest, OnlyTheRequestedSettingsAreLockedTheRestIsTheCameras) {
  Rig rig(where(), "");
  ASSERT_TRUE(rig.rig().camera->open());
  // The body is set to something other than the defaults of ExposureSettings: those must not leak in.
  ASSERT_TRUE(rig.rig().camera->lock({200, 1.0 / 600, 5.6, 24, "tungsten"}));
  auto before = rig.rig().camera->settings();
  ASSERT_TRUE(before);
  SessionPlan p = plan(1, 1, 1);
  p.requested.iso = 400;
  ASSERT_TRUE(rig.start(p));
  auto after = rig.rig().camera->settings();
  ASSERT_TRUE(after);
  EXPECT_EQ(after->iso, 400);
  EXPECT_EQ(after->shutter_s, before->shutter_s) << "the camera's own shutter, not a default";
  EXPECT_EQ(after->aperture_f, before->aperture_f);
  EXPECT_EQ(after->focal_length_mm, before->focal_length_mm);
  const auto stored = rig.status()["plan"];
  EXPECT_EQ(stored["settings"], (nlohmann::json{{"iso", 400}})) << "what was asked";
  EXPECT_EQ(stored["locked_settings"]["shutter_s"], before->shutter_s) << "what was locked";
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// A deferred pause is durable: acknowledged, then the daemon dies; the restarted session still pauses
// at the end of the series instead of shooting past it.
TEST_P(EngineTest, ADeferredPauseSurvivesARestart) {
  {
    Rig rig(where(), "");
    ASSERT_TRUE(rig.start(plan(1, 2, 3)));
    rig.shoot_gt();
    ASSERT_TRUE(rig.confirm({"oil", ""}));
    rig.step();
    ASSERT_TRUE(rig.pause(false));
    EXPECT_EQ(rig.state(), EngineState::Running);
  }
  Rig rig(where(), "");
  ASSERT_TRUE(rig.restore());
  EXPECT_TRUE(rig.status()["pause_requested"].get<bool>());
  rig.drive();
  EXPECT_EQ(rig.state(), EngineState::Paused) << "paused at the end of the oil series, as asked before the restart";
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture WHERE kind = 'flare'"), 3);
}

// Abort with a pipelined shot still unchecked: it is marked rejected, never left looking good.
TEST_P(EngineTest, AbortMarksAnUncheckedShot) {
  Rig rig(where(), "");
  ASSERT_TRUE(rig.start(plan(1, 1, 3)));
  rig.shoot_gt();
  ASSERT_TRUE(rig.confirm({"oil", ""}));
  rig.step();  // shot 1 captured; its check runs with shot 2's capture
  ASSERT_NE(rig.status()["cursor"]["pending_capture_id"], 0);
  ASSERT_TRUE(rig.pause(true));
  ASSERT_TRUE(rig.abort(""));
  EXPECT_EQ(rig.count("SELECT count(*) FROM capture c WHERE kind = 'flare' AND status = 'ok' AND NOT EXISTS "
                      "(SELECT 1 FROM pair p WHERE p.flare_capture_id = c.id)"),
            0);
  EXPECT_EQ(rig.count("SELECT count(*) FROM event WHERE kind = 'shot_unchecked'"), 1);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// #13.1: a check that cannot tell (here: k_sigma so large that every interval straddles the limit) is
// its own prompt with the check's advice — not a rejection of the shot, and never an acceptance.
TEST_P(EngineTest, AnUndeterminedCheckIsItsOwnPromptWithAdvice) {
  Rig rig(where(), "");
  SessionPlan p = plan(1, 1, 1);
  p.check.k_sigma = 100;
  ASSERT_TRUE(rig.start(p));
  rig.shoot_gt();
  ASSERT_TRUE(rig.confirm({"oil", ""}));
  rig.drive();
  ASSERT_EQ(rig.prompt_kind(), "undetermined") << rig.status().dump();
  const auto prompt = rig.status()["prompt"];
  EXPECT_FALSE(prompt.value("advice", "").empty());
  EXPECT_NE(prompt.value("text", "").find("could not tell"), std::string::npos);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 0);
  EXPECT_EQ(rig.count("SELECT count(*) FROM pair WHERE reason LIKE 'undetermined:%'"), 1);
  ASSERT_TRUE(rig.skip());
  rig.drive();
  EXPECT_EQ(rig.state(), EngineState::Done);
}

}  // namespace
}  // namespace flarerig
