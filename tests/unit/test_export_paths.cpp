// #16.10-11: an impossible crop is an error, and an export never writes into (or deletes from) the dataset
// through a symlink in its output folder.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "daemon/catalog/verify.h"
#include "daemon/dataset/export.h"
#include "tests/unit/sim_dataset.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

// Every file under `dir` (for "nothing changed in the dataset").
std::set<std::string> files_under(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.insert(fs::relative(e.path(), dir).string());
  return out;
}

class ExportPathsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("flarerig-export-paths-ds-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    ASSERT_TRUE(make_sim_dataset(root_, ""));
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  void SetUp() override {
    out_ = fs::temp_directory_path() / ("flarerig-export-paths-out-" + std::to_string(::getpid()) + "-" +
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
  // A scene folder of the dataset (where the captures are).
  static fs::path a_scene_folder() {
    for (const auto& e : fs::recursive_directory_iterator(root_ / "sessions"))
      if (e.is_regular_file() && e.path().extension() == ".png") return e.path().parent_path();
    return {};
  }
  static inline fs::path root_;
  fs::path out_;
};

TEST_F(ExportPathsTest, AnImpossibleCropIsAnError) {
  auto c = ro();
  auto o = options();
  o.crop = 100000;
  auto r = export_pairs(c, o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  EXPECT_NE(r.error().message.find("--crop 100000 is larger than the 384x256 frames"), std::string::npos)
      << r.error().message;
  o.layout = "pairs-csv";
  auto csv = export_pairs(c, o);
  ASSERT_FALSE(csv) << "pairs-csv would ignore --crop and exit 0";
  EXPECT_NE(csv.error().message.find("--crop cuts tiles in the flare7k layout"), std::string::npos)
      << csv.error().message;
  o.layout = "flare7k";
  o.crop = 0;
  o.stride = 64;
  EXPECT_FALSE(export_pairs(c, o)) << "--stride without --crop";
}

TEST_F(ExportPathsTest, NeverWritesIntoTheDatasetThroughASymlink) {
  auto c = ro();
  const fs::path scene = a_scene_folder();
  ASSERT_FALSE(scene.empty());
  const auto before = files_under(root_);
  fs::create_directories(out_);
  fs::create_directory_symlink(scene, out_ / "gt");  // OUT/gt -> a scene folder of the dataset
  for (bool copy : {false, true}) {
    for (const char* format : {"png16", "png8"}) {  // linked / copied files, and re-encoded ones
      auto o = options();
      o.copy = copy;
      o.format = format;
      o.force = true;
      auto r = export_pairs(c, o);
      ASSERT_FALSE(r) << format;
      EXPECT_EQ(r.error().code, ErrorCode::BadInput);
      EXPECT_NE(r.error().message.find("leads into the dataset root"), std::string::npos) << r.error().message;
    }
  }
  EXPECT_EQ(files_under(root_), before) << "nothing was added to the dataset";
  auto v = verify_dataset(c, 1, {});
  ASSERT_TRUE(v);
  EXPECT_TRUE(v->orphans.empty()) << "verify finds no orphan";

  // A link out of the export folder elsewhere is refused too.
  const fs::path elsewhere = out_.string() + "-elsewhere";
  fs::create_directories(elsewhere);
  fs::remove(out_ / "gt");
  fs::create_directory_symlink(elsewhere, out_ / "gt");
  auto r = export_pairs(c, options());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("leads outside the export folder"), std::string::npos) << r.error().message;
  EXPECT_TRUE(fs::is_empty(elsewhere));
  fs::remove_all(elsewhere);
}

TEST_F(ExportPathsTest, StaleFileCleanupNeverDeletesThroughASymlink) {
  auto c = ro();
  ASSERT_TRUE(export_pairs(c, options()));
  // OUT/gt swapped for a link into a scene folder, and a manifest listing a dataset file's name under gt/:
  // a pairs-csv re-export (which writes only pairs.csv) removes the files the old manifest listed, and
  // must not remove this one through the link.
  const fs::path scene = a_scene_folder();
  std::string victim;
  for (const auto& e : fs::directory_iterator(scene))
    if (e.is_regular_file()) victim = e.path().filename().string();
  ASSERT_FALSE(victim.empty());
  fs::remove_all(out_ / "gt");
  fs::create_directory_symlink(scene, out_ / "gt");
  nlohmann::json m = nlohmann::json::parse(std::ifstream(out_ / "manifest.json"));
  m["files"] = {"gt/" + victim};
  std::ofstream(out_ / "manifest.json") << m.dump();
  const auto before = files_under(root_);
  auto o = options();
  o.layout = "pairs-csv";
  o.force = true;
  auto r = export_pairs(c, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(fs::exists(scene / victim)) << "deleted a dataset file through OUT/gt";
  EXPECT_EQ(files_under(root_), before);
}

}  // namespace
}  // namespace flarerig
