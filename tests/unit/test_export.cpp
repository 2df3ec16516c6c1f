// Export into a real folder: it refuses to merge into unrelated files, never disagrees with its manifest
// (another --format re-encodes, never through the hard links into the dataset), and crops cover the frame.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "daemon/capture/scripted_session.h"
#include "daemon/catalog/verify.h"
#include "daemon/dataset/export.h"
#include "mocks/sim/sim_camera.h"
#include "mocks/sim/sim_lens_operator.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

class ExportTest : public ::testing::Test {
 protected:
  // 1 scene of 384x256: GT + oil x2 + dust x2, all accepted (no bump).
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("flarerig-export-ds-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    auto cat = Catalog::open(root_);
    ASSERT_TRUE(cat);
    sim::SceneOptions scene;
    scene.size = {384, 256};
    auto world = std::make_shared<sim::SimWorld>(sim::make_night_scene(scene));
    sim::SimCamera cam(world, {});
    sim::SimLensOperator lens(world, scene);
    ScriptedPlan plan;
    plan.degradations = {"oil", "dust"};
    plan.shots_per_degradation = 2;
    plan.operator_name = "ana";
    ASSERT_TRUE(run_scripted_session(*cat, cam, lens, plan));
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  void SetUp() override {
    out_ = fs::temp_directory_path() / ("flarerig-export-out-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(out_);
  }
  void TearDown() override { fs::remove_all(out_); }
  Catalog ro() { return *Catalog::open_read_only(root_); }
  ExportOptions options() const {
    ExportOptions o;
    o.out = out_;
    o.filter.verdict = "all";
    return o;
  }
  nlohmann::json manifest() const {
    std::ifstream m(out_ / "manifest.json");
    return nlohmann::json::parse(m);
  }
  static fs::path root_;
  fs::path out_;
};
fs::path ExportTest::root_;

TEST_F(ExportTest, RefusesAFolderOfUnrelatedFilesUnlessForced) {
  fs::create_directories(out_);
  std::ofstream(out_ / "thesis-notes.txt") << "mine";
  auto c = ro();
  auto refused = export_pairs(c, options());
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::BadInput);
  EXPECT_NE(refused.error().message.find("thesis-notes.txt"), std::string::npos) << refused.error().message;
  EXPECT_NE(refused.error().message.find("--force"), std::string::npos) << refused.error().message;
  EXPECT_FALSE(fs::exists(out_ / "gt")) << "nothing written";
  EXPECT_FALSE(fs::exists(out_ / "manifest.json"));
  auto o = options();
  o.force = true;
  ASSERT_TRUE(export_pairs(c, o));
  EXPECT_TRUE(fs::exists(out_ / "thesis-notes.txt")) << "--force merges, never deletes the folder's own files";
  auto again = export_pairs(c, options());
  ASSERT_TRUE(again) << "a previous flarerig export is a folder an export may go into: " << again.error().message;
  EXPECT_EQ(again->files_unchanged, 8);
  const fs::path empty = out_ / "empty";
  fs::create_directories(empty);
  o = options();
  o.out = empty;
  EXPECT_TRUE(export_pairs(c, o)) << "an empty folder is fine";
  std::ofstream(out_ / "other.json") << "{}";
  fs::create_directories(out_ / "b");
  std::ofstream(out_ / "b" / "manifest.json") << R"({"name": "someone else's"})";
  o.out = out_ / "b";
  EXPECT_FALSE(export_pairs(c, o)) << "a manifest.json that is not a flarerig export's does not count";
}

}  // namespace
}  // namespace flarerig
