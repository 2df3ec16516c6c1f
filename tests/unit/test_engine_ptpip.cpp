// The capture engine on the real gphoto2 driver, against the PTP/IP camera simulator on loopback: flare
// shots are handed over undecoded (the capture loop never waits for a decode) and are decoded, measured
// and checked on the check's thread while the next one is taken; the catalogue ends up the same as with a
// decoded hand-over: every row has its size, every checked shot its light sources and its pair. A restart
// between a shot and its check decodes the pending file from disk.
#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "daemon/analysis/light_sources.h"
#include "compose/backends.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/session_start.h"
#include "drivers/core/image_io.h"
#include "drivers/gphoto2/gphoto2_camera.h"
#include "mocks/ptpip/ptpip_camera.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

class PtpIpSession : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("flarerig-ptpip-session-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "home");
    ::setenv("HOME", (dir_ / "home").c_str(), 1);
    ptpip::PtpIpCameraOptions o;
    o.size = {480, 320};
    o.fixed_frame = true;  // the same frame every time: these tests are about the hand-over, not the check's limits
    auto s = ptpip::PtpIpCamera::start(o);
    ASSERT_TRUE(s) << s.error().message;
    sim_ = std::move(*s);
  }
  void TearDown() override {
    sim_.reset();
    fs::remove_all(dir_);
  }
  // A rig of the gphoto2 camera on the simulator; `camera` points at it for its timings.
  Rig rig(GPhoto2Camera** camera) {
    Rig r;
    auto cam = std::make_unique<GPhoto2Camera>(sim_->gphoto2_port());
    cam->set_capture_timeout(std::chrono::seconds(4));
    *camera = cam.get();
    r.camera = std::move(cam);
    r.lens = std::make_unique<ManualLensOperator>();
    return r;
  }
  static SessionPlan plan(int shots) {
    SessionPlan p;
    p.operator_name = "test";
    p.degradations = 1;
    p.shots = shots;
    p.requested.iso = 400;
    return p;
  }
  static void to_degrade(EngineCore& core) {
    ASSERT_TRUE(core.answer("confirm", nlohmann::json::object()));  // clean
    ASSERT_TRUE(core.answer("confirm", nlohmann::json::object()));  // position
    while (core.wants_work()) core.step();                          // the GT
    ASSERT_TRUE(core.answer("confirm", {{"degradation", "oil"}}));
  }
  std::int64_t count(Catalog& c, const std::string& sql) { return *c.db().query_int(sql); }

  fs::path dir_;
  std::unique_ptr<ptpip::PtpIpCamera> sim_;
};

TEST_F(PtpIpSession, FlareShotsAreHandedOverUndecodedAndCatalogedWhole) {
  auto catalog = Catalog::open(dir_ / "ds");
  ASSERT_TRUE(catalog) << catalog.error().message;
  GPhoto2Camera* camera = nullptr;
  Rig r = rig(&camera);
  EngineCore core(*catalog);
  ASSERT_TRUE(start_capture(core, *catalog, r, plan(3)));
  ASSERT_TRUE(core.answer("confirm", nlohmann::json::object()));
  ASSERT_TRUE(core.answer("confirm", nlohmann::json::object()));
  while (core.wants_work()) core.step();
  EXPECT_GT(camera->last_timings().decode_ms, 0.0) << "the GT is decoded at once: every check reads it";
  ASSERT_TRUE(core.answer("confirm", {{"degradation", "oil"}}));
  int flare_steps = 0;
  while (core.wants_work()) {
    const auto before = count(*catalog, "SELECT count(*) FROM capture WHERE kind = 'flare'");
    core.step();
    if (count(*catalog, "SELECT count(*) FROM capture WHERE kind = 'flare'") > before) {
      ++flare_steps;
      EXPECT_EQ(camera->last_timings().decode_ms, 0.0)
          << "flare shot " << flare_steps << " was decoded on the capture path";
    }
  }
  ASSERT_EQ(core.state(), EngineState::Done) << core.status().dump();
  EXPECT_EQ(flare_steps, 3);
  EXPECT_EQ(count(*catalog, "SELECT count(*) FROM capture WHERE kind = 'flare' AND (width != 480 OR height != 320)"), 0)
      << "the size comes from the file's header";
  EXPECT_EQ(count(*catalog, "SELECT count(*) FROM pair"), 3);
  EXPECT_EQ(count(*catalog, "SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 3);
  // Each flare shot's light sources, found on the check's thread, are the ones of its file on disk.
  auto st = catalog->db().prepare("SELECT c.id, c.path FROM capture c WHERE c.kind = 'flare' ORDER BY c.id");
  ASSERT_TRUE(st);
  int checked = 0;
  while (true) {
    auto row = st->step();
    ASSERT_TRUE(row);
    if (!*row) break;
    const auto id = st->column_int(0);
    auto img = load_linear_image(catalog->root() / st->column_text(1));
    ASSERT_TRUE(img);
    const auto expected = detect_light_sources(to_luminance(img->linear)).size();
    ASSERT_GT(expected, 0u);
    EXPECT_EQ(count(*catalog, "SELECT count(*) FROM light_source WHERE capture_id = " + std::to_string(id)),
              static_cast<std::int64_t>(expected));
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

TEST_F(PtpIpSession, ARestartBetweenAShotAndItsCheckDecodesThePendingFileFromDisk) {
  {
    auto catalog = Catalog::open(dir_ / "ds");
    ASSERT_TRUE(catalog);
    GPhoto2Camera* camera = nullptr;
    Rig r = rig(&camera);
    EngineCore core(*catalog);
    ASSERT_TRUE(start_capture(core, *catalog, r, plan(2)));
    to_degrade(core);
    core.step();  // shot 1 taken and committed, its check not yet run
    ASSERT_EQ(count(*catalog, "SELECT count(*) FROM capture WHERE kind = 'flare'"), 1);
    ASSERT_EQ(count(*catalog, "SELECT count(*) FROM pair"), 0);
    ASSERT_EQ(
        count(*catalog,
              "SELECT count(*) FROM light_source ls JOIN capture c ON c.id = ls.capture_id WHERE c.kind = 'flare'"),
        0);
  }  // the daemon goes away with the shot pending
  auto catalog = Catalog::open(dir_ / "ds");
  ASSERT_TRUE(catalog);
  GPhoto2Camera* camera = nullptr;
  Rig r = rig(&camera);
  EngineCore core(*catalog);
  ASSERT_TRUE(restore_open_session(core, *catalog, r));
  for (int i = 0; i < 20 && core.wants_work(); ++i) core.step();
  ASSERT_EQ(core.state(), EngineState::Done) << core.status().dump();
  EXPECT_EQ(count(*catalog, "SELECT count(*) FROM pair WHERE verdict = 'accepted'"), 2);
  EXPECT_EQ(count(*catalog,
                  "SELECT count(DISTINCT ls.capture_id) FROM light_source ls JOIN capture c ON c.id = ls.capture_id "
                  "WHERE c.kind = 'flare'"),
            2);
}

}  // namespace
}  // namespace flarerig
