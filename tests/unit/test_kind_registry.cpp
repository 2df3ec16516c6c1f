// The session-kind registry (issue #27 item 1): every kind registered once, every method owned by the
// registry, one restore path that finds whichever kind is open, and messages that name the open kind.
#include <algorithm>
#include <filesystem>
#include <set>

#include <unistd.h>

#include <gtest/gtest.h>

#include "daemon/api/request_line.h"
#include "daemon/engine/kind_registry.h"
#include "tests/unit/engine_rig.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

struct TempRoot {
  fs::path path = fs::temp_directory_path() / ("flarerig-kinds-" + std::to_string(::getpid()) + "-" +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempRoot() { fs::remove_all(path); }
  ~TempRoot() { fs::remove_all(path); }
};

MultiviewPlan operator_moved(int views) {
  MultiviewPlan p;
  p.operator_name = "ana";
  p.views = views;
  return p;
}

SessionPlan capture_plan() {
  SessionPlan p;
  p.operator_name = "ana";
  p.scenes = 1;
  return p;
}

TEST(KindRegistry, EveryKindIsRegisteredOnceAndOwnsItsStartRequest) {
  std::set<std::string> names;
  for (const auto& k : session_kinds()) {
    EXPECT_TRUE(names.insert(k.name).second) << k.name << " registered twice";
    EXPECT_FALSE(k.noun.empty());
    ASSERT_FALSE(k.requests.empty()) << k.name;
    EXPECT_TRUE(k.restore) << k.name;
    EXPECT_EQ(find_kind(k.name), &k);
  }
  EXPECT_EQ(names, (std::set<std::string>{"capture", "calibration", "multiview", "sensor"}));
  for (const char* m : {"start", "calibrate", "multiview", "sensor", "confirm", "retake", "skip", "regt"})
    EXPECT_NE(find_kind_request(m), nullptr) << m;
  EXPECT_EQ(find_kind_request("pause"), nullptr) << "pause, resume and abort are the core's";
}

TEST(KindRegistry, TheApiChecksAKindsRequestWithItsOwnCheck) {
  KindRequestChecks checks;
  for (const auto& k : session_kinds())
    for (const auto& r : k.requests) checks.emplace_back(r.method, r.check);
  EXPECT_FALSE(check_request_params("multiview", nlohmann::json::object(), checks)) << "needs a plan";
  EXPECT_TRUE(check_request_params("multiview", {{"plan", nlohmann::json::object()}}, checks));
  EXPECT_FALSE(check_request_params("confirm", {{"note", 3}}, checks));
  auto unknown = check_request_params("frobnicate", nlohmann::json::object(), checks);
  ASSERT_FALSE(unknown);
  for (const auto& m : kind_methods()) EXPECT_NE(unknown.error().message.find(m), std::string::npos) << m;
}

TEST(KindRegistry, TheIsOpenMessageNamesTheOpenKind) {
  TempRoot root;
  EngineRig r(root.path, "");
  ASSERT_TRUE(r.multiview(operator_moved(3)));
  auto capture = r.start(capture_plan());
  ASSERT_FALSE(capture);
  EXPECT_NE(capture.error().message.find("a multiview sequence is open"), std::string::npos) << capture.error().message;
  EXPECT_EQ(capture.error().message.find("calibration"), std::string::npos) << capture.error().message;
  CalibrationPlan cal;
  auto calibrate = r.calibrate(cal);
  ASSERT_FALSE(calibrate);
  EXPECT_NE(calibrate.error().message.find("a multiview sequence is open"), std::string::npos)
      << calibrate.error().message;
  ASSERT_TRUE(r.abort("next"));
  ASSERT_TRUE(r.start(capture_plan()));
  auto mv = r.multiview(operator_moved(3));
  ASSERT_FALSE(mv);
  EXPECT_NE(mv.error().message.find("a capture session is open"), std::string::npos) << mv.error().message;
}

TEST(KindRegistry, ARestoredMultiviewSequenceLogsItsOwnKind) {
  TempRoot root;
  {
    EngineRig r(root.path, "");
    ASSERT_TRUE(r.multiview(operator_moved(3)));
    ASSERT_EQ(r.state(), EngineState::AwaitingOperator);
  }
  EngineRig again(root.path, "");
  ASSERT_TRUE(again.restore());
  EXPECT_EQ(again.status().value("mode", ""), "multiview");
  EXPECT_EQ(again.state(), EngineState::AwaitingOperator);
  EXPECT_EQ(again.count("SELECT count(*) FROM event WHERE kind = 'multiview_restored'"), 1);
  EXPECT_EQ(again.count("SELECT count(*) FROM event WHERE kind = 'calibration_restored'"), 0);
}

TEST(KindRegistry, ARestoredCaptureSessionKeepsItsEventName) {
  TempRoot root;
  {
    EngineRig r(root.path, "");
    ASSERT_TRUE(r.start(capture_plan()));
  }
  EngineRig again(root.path, "");
  ASSERT_TRUE(again.restore());
  EXPECT_EQ(again.status().value("mode", ""), "capture");
  EXPECT_EQ(again.count("SELECT count(*) FROM event WHERE kind = 'session_restored'"), 1);
}

// The core carries a kind's cursor as the kind's own struct (issue #27 item 2): the kind reads and
// writes fields, and the JSON form exists only to be persisted.
TEST(DurableCursor, HoldsTheKindsStructAndPersistsItsOwnForm) {
  Cursor c;
  c.scene = 2;
  c.scene_id = 7;
  DurableCursor held = c;
  EXPECT_EQ(held.as<Cursor>().scene_id, 7);
  held.as<Cursor>().degradation_id = 9;  // what a step's write does with the id it inserted
  DurableCursor copy = held;             // a copy holds the struct, not a cursor of a cursor
  EXPECT_EQ(copy.as<Cursor>().degradation_id, 9);
  EXPECT_EQ(copy.to_json(), held.as<Cursor>().to_json());
  auto back = Cursor::from_json(held.to_json());
  ASSERT_TRUE(back);
  EXPECT_EQ(back->scene, 2);
  EXPECT_EQ(back->scene_id, 7);
  EXPECT_EQ(back->degradation_id, 9);
}

TEST(DurableCursor, TheIdAStepInsertedIsInTheCommittedCursorAndInMemory) {
  TempRoot root;
  EngineRig r(root.path, "");
  ASSERT_TRUE(r.start(capture_plan()));
  ASSERT_TRUE(r.confirm({}));  // CLEAN: the step inserts the scene row and writes its id into the cursor
  const auto scene_id = r.count("SELECT id FROM scene");
  ASSERT_GT(scene_id, 0);
  EXPECT_EQ(r.status()["cursor"]["scene_id"], scene_id) << "memory";
  EXPECT_EQ(r.count("SELECT json_extract(cursor_json, '$.scene_id') FROM session_progress"), scene_id) << "durable";
}

}  // namespace
}  // namespace flarerig
