// Export into a real folder: it refuses to merge into unrelated files, never disagrees with its manifest
// (another --format re-encodes, never through the hard links into the dataset), and crops cover the frame.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "daemon/catalog/verify.h"
#include "daemon/dataset/export.h"
#include "daemon/dataset/export_tiles.h"
#include "drivers/core/durable_file.h"
#include "mocks/sim/sim_camera.h"
#include "tests/unit/sim_dataset.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

class ExportTest : public ::testing::Test {
 protected:
  // 1 scene of 384x256: GT + oil x2 + dust x2, all accepted (no bump).
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("flarerig-export-ds-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    ASSERT_TRUE(make_sim_dataset(root_, ""));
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
  EXPECT_EQ(again->files_unchanged, 12) << "4 x (gt, input, mask)";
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
  auto linear = options();
  linear.format = "png16";
  auto first = export_pairs(c, linear);
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first->files_linked, 8) << "png16 from png16 frames: hard links by default";
  EXPECT_EQ(first->files_written, 4) << "the masks";
  EXPECT_EQ(first->warnings.size(), 1u) << "linear light is not what Flare7K's code reads";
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
  EXPECT_EQ(re->files_written, 12) << "4 x (gt, input, mask)";
  EXPECT_EQ(re->files_unchanged, 0) << "the 16-bit files are not 'unchanged' png8 files";
  EXPECT_TRUE(re->warnings.empty()) << "png8 is what Flare7K reads";
  EXPECT_EQ(manifest()["format"], "png8");
  EXPECT_EQ(manifest()["complete"], true);
  const auto written = manifest();  // named: a range over a temporary's member would dangle
  for (const auto& e : written["entries"])
    for (const auto& f : e["files"]) EXPECT_EQ(depth_of(out_ / f.get<std::string>()), CV_8U) << f;
  // The dataset's own files were never written through: every SHA-256 still verifies, still 16-bit.
  auto v = verify_dataset(c, 2);
  ASSERT_TRUE(v);
  EXPECT_TRUE(v->ok()) << v->to_json().dump();
  EXPECT_EQ(v->files_checked, 5);
  EXPECT_EQ(depth_of(root_ / "sessions/s0001/scene-01/gt-01.png"), CV_16U);

  auto again = export_pairs(c, o);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->files_unchanged, 12) << "same settings again: nothing changes";
  // Back to png16 and to another extension: links again, and the files no manifest lists are gone.
  o.format = "tiff";
  auto tiff = export_pairs(c, o);
  ASSERT_TRUE(tiff) << tiff.error().message;
  EXPECT_EQ(tiff->files_removed, 8) << "the png8 files of the previous export (the masks keep their names)";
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
  EXPECT_EQ(redo->files_written, 12);
  EXPECT_EQ(redo->files_unchanged, 0);
  EXPECT_EQ(manifest()["complete"], true);
}

TEST(ExportTiles, CoverOverlapsTheLastRowDropCountsWhatItLeavesOut) {
  // The user's case: --crop 512 on 1024x683 frames.
  auto cover = plan_tiles({1024, 683}, 512, 0, "cover");
  ASSERT_TRUE(cover);
  EXPECT_EQ(cover->columns, 2);
  EXPECT_EQ(cover->rows, 2);
  EXPECT_EQ(cover->tiles.back(), cv::Rect(512, 171, 512, 512)) << "the last row is flush with the bottom edge";
  EXPECT_EQ(cover->overlap_y_px, 341);
  EXPECT_EQ(cover->dropped_bottom_px, 0);
  cv::Mat covered = cv::Mat::zeros(683, 1024, CV_8U);
  for (const auto& t : cover->tiles) covered(t).setTo(1);
  EXPECT_EQ(cv::countNonZero(covered), 1024 * 683) << "every pixel is in a tile";
  EXPECT_NE(describe_tile_plan({1024, 683}, 512, *cover).find("last row overlaps by 341 px"), std::string::npos);
  auto drop = plan_tiles({1024, 683}, 512, 0, "drop");
  ASSERT_TRUE(drop);
  EXPECT_EQ(drop->tiles.size(), 2u);
  EXPECT_EQ(drop->dropped_bottom_px, 171);
  EXPECT_EQ(drop->dropped_right_px, 0);
  EXPECT_NE(describe_tile_plan({1024, 683}, 512, *drop).find("171 px at the bottom dropped"), std::string::npos);
  auto strided = plan_tiles({1000, 600}, 400, 300, "cover");
  ASSERT_TRUE(strided);
  std::vector<int> xs;
  for (const auto& t : strided->tiles)
    if (t.y == 0) xs.push_back(t.x);
  EXPECT_EQ(xs, (std::vector<int>{0, 300, 600}));
  EXPECT_FALSE(plan_tiles({1024, 683}, 700, 0, "cover")) << "a crop larger than the frame is bad input";
  EXPECT_FALSE(plan_tiles({1024, 683}, 512, 0, "shrink"));
}

TEST_F(ExportTest, CropCoversTheWholeFrameAndTheManifestSaysHow) {
  auto c = ro();
  auto o = options();
  o.crop = 100;  // 384x256 frames: 84 px right and 56 px bottom left over
  auto r = export_pairs(c, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->files_written, 4 * 3 * 4 * 3) << "4 pairs x (gt + input + mask) x 4 x 3 tiles";
  ASSERT_EQ(r->crop_notes.size(), 1u);
  EXPECT_NE(r->crop_notes[0].find("last column overlaps by 16 px"), std::string::npos) << r->crop_notes[0];
  auto m = manifest();
  EXPECT_EQ(m["crop_policy"], "cover");
  EXPECT_EQ(m["entries"][0]["tiles"]["rows"], 3);
  EXPECT_TRUE(fs::exists(out_ / "gt" / (m["entries"][0]["name"].get<std::string>() + "_y00156_x00284.png")))
      << "the last tile is flush with the corner";
  o.crop_policy = "drop";
  EXPECT_FALSE(export_pairs(c, o)) << "another policy is another export: --force";
  o.force = true;
  auto d = export_pairs(c, o);
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(manifest()["entries"][0]["tiles"]["dropped_right_px"], 84);
  EXPECT_EQ(manifest()["entries"][0]["tiles"]["dropped_bottom_px"], 56);
  EXPECT_EQ(d->files_removed, 4 * 3 * (12 - 6))
      << "the overlapping tiles (gt, input, mask) of the cover export are gone";
  EXPECT_NE(d->crop_notes[0].find("84 px at the right dropped, 56 px at the bottom dropped"), std::string::npos)
      << d->crop_notes[0];
  o.crop = 300;
  auto too_big = export_pairs(c, o);
  ASSERT_FALSE(too_big);
  EXPECT_NE(too_big.error().message.find("larger than the 384x256 frames"), std::string::npos)
      << too_big.error().message;
}

}  // namespace
}  // namespace flarerig
