// Export into a real folder: it refuses to merge into unrelated files, never disagrees with its manifest
// (another --format re-encodes, never through the hard links into the dataset), and crops cover the frame.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "daemon/capture/scripted_session.h"
#include "daemon/catalog/verify.h"
#include "daemon/dataset/export.h"
#include "drivers/core/durable_file.h"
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

int depth_of(const fs::path& png) { return cv::imread(png.string(), cv::IMREAD_UNCHANGED).depth(); }

TEST_F(ExportTest, AnotherFormatReencodesNeverThroughTheLinksIntoTheDataset) {
  auto c = ro();
  auto first = export_pairs(c, options());
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first->files_linked, 8) << "png16 from png16 frames: hard links by default";
  const auto m16 = manifest();
  const fs::path input0 = out_ / m16["entries"][0]["files"][1].get<std::string>();
  ASSERT_EQ(depth_of(input0), CV_16U);
  // A leftover temporary of an interrupted run that is itself a hard link into the dataset.
  const fs::path gt0 = out_ / m16["entries"][0]["files"][0].get<std::string>();
  fs::create_hard_link(gt0, gt0.parent_path() / ("." + gt0.filename().string() + ".part"));

  auto o = options();
  o.format = "png8";
  auto refused = export_pairs(c, o);
  ASSERT_FALSE(refused) << "other settings into a previous export: refused without --force";
  EXPECT_EQ(refused.error().code, ErrorCode::BadInput);
  EXPECT_NE(refused.error().message.find("png16"), std::string::npos) << refused.error().message;
  EXPECT_NE(refused.error().message.find("--force"), std::string::npos) << refused.error().message;
  EXPECT_EQ(manifest()["format"], "png16") << "the manifest is untouched when refused";
  EXPECT_EQ(depth_of(input0), CV_16U);

  o.force = true;
  auto re = export_pairs(c, o);
  ASSERT_TRUE(re) << re.error().message;
  EXPECT_EQ(re->files_written, 8);
  EXPECT_EQ(re->files_unchanged, 0) << "the 16-bit files are not 'unchanged' png8 files";
  EXPECT_EQ(manifest()["format"], "png8");
  EXPECT_EQ(manifest()["complete"], true);
  for (const auto& e : manifest()["entries"])
    for (const auto& f : e["files"]) EXPECT_EQ(depth_of(out_ / f.get<std::string>()), CV_8U) << f;
  // The dataset's own files were never written through: every SHA-256 still verifies, still 16-bit.
  auto v = verify_dataset(c, 2);
  ASSERT_TRUE(v);
  EXPECT_TRUE(v->ok()) << v->to_json().dump();
  EXPECT_EQ(v->files_checked, 5);
  EXPECT_EQ(depth_of(root_ / "sessions/s0001/scene-01/gt-01.png"), CV_16U);

  auto again = export_pairs(c, o);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->files_unchanged, 8) << "same settings again: nothing changes";
  // Back to png16 and to another extension: links again, and the files no manifest lists are gone.
  o.format = "tiff";
  auto tiff = export_pairs(c, o);
  ASSERT_TRUE(tiff) << tiff.error().message;
  EXPECT_EQ(tiff->files_removed, 8) << "the png8 files of the previous export";
  EXPECT_FALSE(fs::exists(input0));
  int images = 0;
  for (const auto& e : fs::recursive_directory_iterator(out_)) images += e.path().extension() == ".tiff";
  EXPECT_EQ(images, 8);
}

TEST_F(ExportTest, AnInterruptedExportIsRedoneInFull) {
  auto c = ro();
  auto o = options();
  o.format = "png8";
  ASSERT_TRUE(export_pairs(c, o));
  // As the manifest stands while files change: the next run may not trust any file.
  auto m = manifest();
  m["complete"] = false;
  std::ofstream(out_ / "manifest.json") << m.dump();
  auto redo = export_pairs(c, o);
  ASSERT_TRUE(redo) << redo.error().message;
  EXPECT_EQ(redo->files_written, 8);
  EXPECT_EQ(redo->files_unchanged, 0);
  EXPECT_EQ(manifest()["complete"], true);
}

}  // namespace
}  // namespace flarerig
