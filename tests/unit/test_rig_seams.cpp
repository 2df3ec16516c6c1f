// The rig the engine is handed (issue #27 item 3): devices a plan names come from the rig's device
// factory (the engine builds none itself), and a kind tells the lens operator when its session begins
// and ends (the sim decides what its world does; the engine knows no lab).
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/unit/engine_rig.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

struct TempRoot {
  fs::path path = fs::temp_directory_path() / ("flarerig-seams-" + std::to_string(::getpid()) + "-" +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempRoot() { fs::remove_all(path); }
  ~TempRoot() { fs::remove_all(path); }
};

// Forwards to the rig's own lens operator and records the session hooks it was called with.
class RecordingLens final : public LensOperator {
 public:
  explicit RecordingLens(std::unique_ptr<LensOperator> inner) : inner_(std::move(inner)) {}
  void start_scene(int i) override { inner_->start_scene(i); }
  void clean_lens() override { inner_->clean_lens(); }
  void apply_degradation(const std::string& k, int i) override { inner_->apply_degradation(k, i); }
  void session_began(const std::string& kind, const std::string& lens_state) override {
    calls->push_back("began " + kind + " " + lens_state);
    inner_->session_began(kind, lens_state);
  }
  void session_ended() override {
    calls->push_back("ended");
    inner_->session_ended();
  }
  std::shared_ptr<std::vector<std::string>> calls = std::make_shared<std::vector<std::string>>();

 private:
  std::unique_ptr<LensOperator> inner_;
};

MultiviewPlan on_slider(const std::string& slider) {
  MultiviewPlan p;
  p.operator_name = "ana";
  p.views = 3;
  p.slider = slider;
  return p;
}

TEST(RigSeams, ASliderThePlanNamesComesFromTheRigsDeviceFactory) {
  TempRoot root;
  EngineRig r(root.path, "");
  auto asked = std::make_shared<std::vector<std::string>>();
  auto devices = std::make_shared<DeviceRegistry>();
  devices->add_plate("grbl", [asked](const std::string& argument) -> Result<std::unique_ptr<Plate>> {
    asked->push_back(argument);
    return fail(ErrorCode::NotFound, "fake factory: no such port " + argument);
  });
  r.rig().devices = devices;
  auto started = r.multiview(on_slider("grbl:/dev/ttyFAKE"));
  ASSERT_FALSE(started);
  EXPECT_EQ(*asked, std::vector<std::string>{"/dev/ttyFAKE"});
  EXPECT_NE(started.error().message.find("fake factory"), std::string::npos) << started.error().message;
  EXPECT_EQ(r.state(), EngineState::Idle);
}

TEST(RigSeams, ARigWithoutADeviceFactoryRefusesAPlanThatNamesADevice) {
  TempRoot root;
  EngineRig r(root.path, "");
  r.rig().devices = nullptr;
  auto started = r.multiview(on_slider("grbl:/dev/ttyFAKE"));
  ASSERT_FALSE(started);
  EXPECT_NE(started.error().message.find("makes no devices"), std::string::npos) << started.error().message;
}

TEST(RigSeams, TheLensOperatorHearsACalibrationRunBeginAndEnd) {
  TempRoot root;
  EngineRig r(root.path, "", /*plate=*/true);
  auto lens = std::make_unique<RecordingLens>(std::move(r.rig().lens));
  auto calls = lens->calls;
  r.rig().lens = std::move(lens);
  CalibrationPlan p;
  p.lens_state = "oil";
  p.grid_x = 2;
  p.grid_y = 1;
  p.span_x_mm = 30;
  p.span_y_mm = 0;
  p.brackets_s = {1.0 / 10000, 1.0 / 100};
  p.settle_ms = 0;
  ASSERT_TRUE(r.calibrate(p));
  EXPECT_EQ(*calls, std::vector<std::string>{"began calibration oil"});
  ASSERT_TRUE(r.abort("seam test"));
  EXPECT_EQ(*calls, (std::vector<std::string>{"began calibration oil", "ended"}));
}

}  // namespace
}  // namespace flarerig
