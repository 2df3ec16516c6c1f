// Shot recording and the scripted session: durable files, hashes, one transaction, pairs and verdicts.
#include <filesystem>

#include <gtest/gtest.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/engine/scripted_session.h"
#include "drivers/core/sha256.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig {
namespace {

class DemoLens : public LensOperator {
 public:
  explicit DemoLens(std::shared_ptr<optics::SimWorld> w) : world_(std::move(w)) {}
  void start_scene(int) override { ++scenes; }
  void clean_lens() override {
    world_->lens = *optics::lens_preset("clean", 1);
    ++cleans;
  }
  void apply_degradation(const std::string& kind, int i) override {
    world_->lens = *optics::lens_preset(kind, 10 + i);
    applied.push_back(kind);
  }
  int scenes = 0, cleans = 0;
  std::vector<std::string> applied;

 private:
  std::shared_ptr<optics::SimWorld> world_;
};

class Recording : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() / ("flarerig-rec-" + std::to_string(::getpid()) + "-" +
                                                      ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(root_);
    optics::SceneOptions o;
    o.size = {512, 384};
    o.seed = 5;
    world_ = std::make_shared<optics::SimWorld>(optics::make_night_scene(o));
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  std::filesystem::path root_;
  std::shared_ptr<optics::SimWorld> world_;
};

TEST_F(Recording, DurableShotIsHashedAndNeverOverwritten) {
  sim::SimCamera cam(world_, {});
  ASSERT_TRUE(cam.open());
  auto shot = take_durable_shot(cam, root_, "s/a/gt-01");
  ASSERT_TRUE(shot) << shot.error().message;
  EXPECT_EQ(shot->relative_path, "s/a/gt-01.png");
  EXPECT_TRUE(std::filesystem::exists(root_ / "s/a/gt-01.png"));
  EXPECT_FALSE(std::filesystem::exists(root_ / "s/a/.gt-01.png.part"));
  EXPECT_EQ(shot->sha256, *sha256_file(root_ / "s/a/gt-01.png"));
  auto again = take_durable_shot(cam, root_, "s/a/gt-01");
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("overwrite"), std::string::npos);
}

TEST_F(Recording, FailedCommitLeavesNoRow) {
  auto cat = Catalog::open(root_);
  ASSERT_TRUE(cat);
  sim::SimCamera cam(world_, {});
  ASSERT_TRUE(cam.open());
  auto shot = take_durable_shot(cam, root_, "x/gt-01");
  ASSERT_TRUE(shot);
  CaptureRow row;
  row.kind = "gt";
  auto id = commit_shot(*cat, *shot, row, {}, [](RowId) -> Status { return fail(ErrorCode::Io, "disk full"); });
  ASSERT_FALSE(id);
  EXPECT_EQ(*cat->db().query_int("SELECT count(*) FROM capture"), 0) << "row and extras commit together or not at all";
  EXPECT_TRUE(std::filesystem::exists(root_ / "x/gt-01.png")) << "the file is kept for reconciliation";
}

TEST_F(Recording, ScriptedSessionPairsEveryFlareShotAndFlagsTheBump) {
  auto cat = Catalog::open(root_);
  ASSERT_TRUE(cat);
  sim::SimCameraOptions opt;
  opt.faults = *sim::parse_faults("bump@4");  // shot 1 = GT, 2-3 oil, 4-5 dust
  Rig rig;
  rig.camera = std::make_unique<sim::SimCamera>(world_, opt);
  rig.lens = std::make_unique<DemoLens>(world_);
  const auto& lens = static_cast<const DemoLens&>(*rig.lens);
  ScriptedPlan plan;
  plan.degradations = {"oil", "dust"};
  plan.shots_per_degradation = 2;  // a rejected shot is skipped (the script's default)
  auto r = run_scripted_session(*cat, rig, plan);
  ASSERT_TRUE(r) << r.error().message;
  // GT, oil 1-2, dust 1 (rejected), dust 2 captured while dust 1 was checked (invalidated), dust 2 again.
  ASSERT_EQ(r->shots.size(), 6u);
  EXPECT_EQ(lens.applied, (std::vector<std::string>{"oil", "dust"}));
  EXPECT_TRUE(r->shots[1].accepted) << r->shots[1].check.reason;
  EXPECT_TRUE(r->shots[2].accepted) << r->shots[2].check.reason;
  EXPECT_FALSE(r->shots[3].accepted);
  EXPECT_NE(r->shots[3].check.reason.find("moved"), std::string::npos);
  EXPECT_NEAR(r->shots[3].check.dx, 2.5, 0.1);
  auto s = cat->stats();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->pairs_accepted, 2);
  EXPECT_EQ(s->pairs_rejected, 2);
  EXPECT_EQ(s->captures_by_kind["gt"], 1);
  EXPECT_EQ(s->captures_by_kind["flare"], 5);
  EXPECT_EQ(*cat->db().query_int("SELECT count(*) FROM capture WHERE status = 'rejected'"), 3);
  EXPECT_FALSE(r->shots[4].accepted) << "captured while a rejected shot was checked: never paired";
  EXPECT_GT(*cat->db().query_int("SELECT count(*) FROM light_source"), 0);
  EXPECT_EQ(*cat->db().query_int("SELECT count(*) FROM session WHERE status = 'done'"), 1);
  // Every catalogued file exists and hashes to its row.
  auto st = cat->db().prepare("SELECT path, sha256 FROM capture");
  ASSERT_TRUE(st);
  while (*st->step()) EXPECT_EQ(*sha256_file(root_ / st->column_text(0)), st->column_text(1));
}

}  // namespace
}  // namespace flarerig
