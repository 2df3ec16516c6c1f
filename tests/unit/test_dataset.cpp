// Dataset tools: query filters and output shapes, read-only SQL, verify, export (idempotent, names that
// cannot escape), and the pair metrics against hand-computed values.
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "daemon/catalog/queries.h"
#include "daemon/catalog/verify.h"
#include "daemon/dataset/export.h"
#include "daemon/dataset/pair_metrics.h"
#include "mocks/sim/sim_camera.h"
#include "tests/support/pg_server.h"
#include "tests/unit/sim_dataset.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

enum class Engine { Sqlite, Postgres };

// One dataset per engine for the suite: 1 scene, GT + oil x2 + dust x2 with a bump at shot 5 (1 rejected
// pair); its catalogue in ROOT/catalog.sqlite, or on a real PostgreSQL server (tests/support/pg_server.h).
class DatasetTest : public ::testing::TestWithParam<Engine> {
 protected:
  struct Dataset {
    CatalogLocation where;
  };
  static void TearDownTestSuite() {
    for (auto& [_, d] : datasets_) fs::remove_all(d.where.root);
    datasets_.clear();
    server_.reset();
  }
  void SetUp() override {
    if (datasets_.contains(GetParam())) return;
    const bool pg = GetParam() == Engine::Postgres;
    Dataset d;
    d.where.root = fs::temp_directory_path() / ("flarerig-dataset-" + std::to_string(::getpid()) + (pg ? "-pg" : ""));
    fs::remove_all(d.where.root);
    if (pg) {
      auto s = test::PgServer::start();
      ASSERT_TRUE(s) << s.error().message;
      server_.emplace(std::move(*s));
      auto url = server_->create_database("dataset");
      ASSERT_TRUE(url) << url.error().message;
      d.where.url = *url;
    }
    ASSERT_TRUE(make_sim_dataset(d.where, "bump@5"));
    auto cat = open_catalog(d.where);
    ASSERT_TRUE(cat) << cat.error().message;
    // A degradation note that tries to escape: it must never reach a file name.
    ASSERT_TRUE(cat->db().exec("UPDATE degradation SET description = '../../etc/passwd' WHERE kind = 'dust'"));
    datasets_.emplace(GetParam(), d);
  }
  const CatalogLocation& where() const { return datasets_.at(GetParam()).where; }
  Catalog ro() {
    auto c = open_catalog_read_only(where());
    if (!c) throw std::runtime_error("read-only open failed: " + c.error().message);  // the test fails, not the suite
    return std::move(*c);
  }
  static inline std::map<Engine, Dataset> datasets_;
  static inline std::optional<test::PgServer> server_;
};

INSTANTIATE_TEST_SUITE_P(Engines, DatasetTest, ::testing::Values(Engine::Sqlite, Engine::Postgres),
                         [](const auto& info) { return info.param == Engine::Sqlite ? "Sqlite" : "Postgres"; });

TEST_P(DatasetTest, PairFiltersSelectWhatTheySay) {
  auto c = ro();
  PairFilter f;
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 3u) << "accepted by default";
  f.verdict = "all";
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 4u);
  f.verdict = "rejected";
  auto rejected = table_to_json(*query_pairs(c, f));
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_EQ(rejected[0]["degradation"], "dust");
  EXPECT_GT(rejected[0]["shift_px"].get<double>(), 1.0);
  f = {};
  f.degradation = "oil";
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 2u);
  f = {};
  f.verdict = "all";
  f.max_shift_px = 0.25;
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 3u);
  f.operator_name = "bo";
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 0u);
  f = {};
  f.verdict = "all";
  f.min_shift_px = 1.0;
  auto moved = table_to_json(*query_pairs(c, f));
  ASSERT_EQ(moved.size(), 1u) << "only the bumped shot moved more than 1 px";
  EXPECT_EQ(moved[0]["verdict"], "rejected");
  f.max_shift_px = 0.5;
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 0u) << "min and max together: an empty range";
  f = {};
  f.min_confidence = 1.01;
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 0u);
  f = {};
  f.since = "2000-01-01";
  f.until = "2999-01-01";
  f.min_light_sources = 1;
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 3u);
  f.until = "2000-01-02";
  EXPECT_EQ(query_pairs(c, f)->rows.size(), 0u);
  f = {};
  f.verdict = "all";
  f.sort = "shift";
  f.descending = true;
  f.limit = 1;
  auto top = table_to_json(*query_pairs(c, f));
  ASSERT_EQ(top.size(), 1u);
  EXPECT_EQ(top[0]["verdict"], "rejected") << "largest shift first";
  f.sort = "x; DROP TABLE pair";
  EXPECT_FALSE(query_pairs(c, f)) << "sort keys come from a fixed list";
}

TEST(DatasetTables, SelectColumnsPicksAndOrdersOrNamesTheKnownOnes) {
  Table t{{"a", "b", "c"}, {{std::int64_t{1}, std::string("x"), 2.5}}};
  auto picked = select_columns(t, {"c", "a"});
  ASSERT_TRUE(picked);
  EXPECT_EQ(picked->columns, (std::vector<std::string>{"c", "a"}));
  EXPECT_EQ(table_to_csv(*picked), "c,a\n2.5,1\n");
  auto unknown = select_columns(t, {"a", "shift"});
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::BadInput);
  EXPECT_NE(unknown.error().message.find("no column 'shift'; the columns are: a, b, c"), std::string::npos)
      << unknown.error().message;
}

TEST(DatasetTables, CsvAndJsonShapes) {
  Table t{{"a", "b"}, {{std::int64_t{1}, std::string("x,\"y\"")}, {nullptr, 2.5}}};
  EXPECT_EQ(table_to_csv(t), "a,b\n1,\"x,\"\"y\"\"\"\n,2.5\n");
  auto j = table_to_json(t);
  EXPECT_EQ(j[0]["a"], 1);
  EXPECT_TRUE(j[1]["a"].is_null());
  EXPECT_DOUBLE_EQ(j[1]["b"].get<double>(), 2.5);
}

TEST_P(DatasetTest, SqlIsReadOnlyAndTimeLimited) {
  auto c = ro();
  auto n = run_sql(c, "SELECT count(*) AS n FROM capture", std::chrono::milliseconds(1000));
  ASSERT_TRUE(n);
  EXPECT_EQ(std::get<std::int64_t>(n->rows[0][0]), 5);
  auto write = run_sql(c, "DELETE FROM capture", std::chrono::milliseconds(1000));
  ASSERT_FALSE(write);
  EXPECT_NE(write.error().message.find("read-only"), std::string::npos);
  auto slow = run_sql(c, "WITH RECURSIVE r(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM r) SELECT count(*) FROM r",
                      std::chrono::milliseconds(100));
  ASSERT_FALSE(slow);
  EXPECT_EQ(slow.error().code, ErrorCode::Timeout);
  auto pair = show_pair(c, 1);
  ASSERT_TRUE(pair);
  EXPECT_TRUE((*pair)["gt"].contains("light_sources"));
}

TEST_P(DatasetTest, ExportIsIdempotentAndNamesCannotEscape) {
  const fs::path out = fs::temp_directory_path() / ("flarerig-export-" + std::to_string(::getpid()));
  fs::remove_all(out);
  auto c = ro();
  ExportOptions o;
  o.out = out;
  o.filter.verdict = "all";
  auto first = export_pairs(c, o);
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first->pairs, 4);
  EXPECT_EQ(first->files_linked + first->files_written, 12) << "4 x (input, gt, mask)";
  auto again = export_pairs(c, o);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->files_unchanged, 12) << "re-running changes nothing";
  EXPECT_EQ(again->files_linked + again->files_written, 0);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (!e.is_regular_file()) continue;
    ++files;
    const auto rel = fs::relative(e.path(), out).generic_string();
    EXPECT_EQ(rel.find(".."), std::string::npos) << rel;
  }
  EXPECT_EQ(files, 13);  // 4 input + 4 gt + 4 mask + manifest
  EXPECT_FALSE(fs::exists(out / "etc"));
  std::ifstream m(out / "manifest.json");
  auto manifest = nlohmann::json::parse(m);
  EXPECT_EQ(manifest["entries"].size(), 4u);
  // One GT serves every flare shot of its scene: the gt/ files are the same bytes.
  const auto e0 = manifest["entries"][0], e1 = manifest["entries"][1];
  EXPECT_EQ(e0["gt_sha256"], e1["gt_sha256"]);
  o.out = where().root / "inside";
  EXPECT_FALSE(export_pairs(c, o)) << "an export never writes into the dataset";
  fs::remove_all(out);
}

TEST_P(DatasetTest, VerifyFindsMissingAlteredAndOrphanFiles) {
  // SQLite: a copy of the dataset root (it carries its catalogue). PostgreSQL: the catalogue is the
  // server's, so the root itself is altered, and put back at the end.
  const bool pg = GetParam() == Engine::Postgres;
  CatalogLocation at = where();
  if (!pg) {
    at.root = fs::temp_directory_path() / ("flarerig-verify-" + std::to_string(::getpid()));
    fs::remove_all(at.root);
    fs::copy(where().root, at.root, fs::copy_options::recursive);
  }
  {
    auto c = *open_catalog_read_only(at);
    auto clean = verify_dataset(c, 2);
    ASSERT_TRUE(clean);
    EXPECT_TRUE(clean->ok()) << clean->to_json().dump();
    EXPECT_EQ(clean->files_checked, 5);
  }
  const fs::path scene = at.root / "sessions/s0001/scene-01";
  const fs::path keep = fs::temp_directory_path() / ("flarerig-verify-keep-" + std::to_string(::getpid()));
  fs::remove_all(keep);
  fs::create_directories(keep);
  fs::copy_file(scene / "flare-d01-oil-01.png", keep / "1.png");
  fs::copy_file(scene / "flare-d01-oil-02.png", keep / "2.png");
  fs::remove(scene / "flare-d01-oil-01.png");
  { std::ofstream(scene / "flare-d01-oil-02.png", std::ios::binary | std::ios::app) << "x"; }
  { std::ofstream(scene / "stray.png") << "?"; }
  auto c = *open_catalog_read_only(at);
  auto r = verify_dataset(c, 2);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->ok());
  EXPECT_EQ(r->missing, std::vector<std::string>{"sessions/s0001/scene-01/flare-d01-oil-01.png"});
  EXPECT_EQ(r->altered, std::vector<std::string>{"sessions/s0001/scene-01/flare-d01-oil-02.png"});
  EXPECT_EQ(r->orphans, std::vector<std::string>{"sessions/s0001/scene-01/stray.png"});
  EXPECT_TRUE(fs::exists(scene / "stray.png")) << "verify never deletes";
  if (pg) {
    fs::remove(scene / "stray.png");
    fs::copy_file(keep / "1.png", scene / "flare-d01-oil-01.png");
    fs::copy_file(keep / "2.png", scene / "flare-d01-oil-02.png", fs::copy_options::overwrite_existing);
  } else {
    fs::remove_all(at.root);
  }
  fs::remove_all(keep);
}

TEST(PairMetrics, PsnrAndSsimAgainstHandComputedValues) {
  cv::Mat gt(64, 64, CV_32F, cv::Scalar(0.5)), off(64, 64, CV_32F, cv::Scalar(0.6));
  EXPECT_NEAR(psnr(off, gt), 20.0, 1e-5) << "MSE 0.01 -> 20 dB (inputs are float32)";
  EXPECT_NEAR(psnr(gt, gt), 100.0, 1e-9) << "capped";
  // Constant images: SSIM = (2 mu_x mu_y + C1) / (mu_x^2 + mu_y^2 + C1), the contrast term is 1.
  EXPECT_NEAR(ssim(off, gt), (2 * 0.5 * 0.6 + 1e-4) / (0.25 + 0.36 + 1e-4), 1e-7);
  cv::Mat noise(64, 64, CV_32F);
  cv::randu(noise, 0.0, 1.0);
  EXPECT_NEAR(ssim(noise, noise), 1.0, 1e-12);
  cv::Mat mask(64, 64, CV_8U, cv::Scalar(0));
  mask(cv::Rect(0, 0, 32, 64)).setTo(255);
  cv::Mat half = gt.clone();
  half(cv::Rect(32, 0, 32, 64)).setTo(0.7);
  EXPECT_NEAR(psnr(half, gt, mask), 100.0, 1e-9) << "only the masked half counts";
  EXPECT_NEAR(psnr(half, gt), 10 * std::log10(1 / (0.5 * 0.04)), 1e-5);
}

TEST_P(DatasetTest, EvalScoresPredictionsAndTheBaseline) {
  auto c = ro();
  EvalOptions o;
  o.baseline = true;
  auto base = evaluate_pairs(c, o);
  ASSERT_TRUE(base) << base.error().message;
  EXPECT_EQ(base->per_pair.size(), 3u);
  EXPECT_LT(base->mean["psnr"].get<double>(), 60.0) << "flare inputs are not the GT";
  // A perfect model: its outputs are the GTs, named like the export.
  const fs::path pred = fs::temp_directory_path() / ("flarerig-pred-" + std::to_string(::getpid()));
  fs::remove_all(pred);
  ExportOptions x;
  x.out = pred / "export";
  x.copy = true;
  x.format = "png16";  // the GT's own 16 bits: a perfect linear score
  ASSERT_TRUE(export_pairs(c, x));
  fs::create_directories(pred / "out");
  for (const auto& e : fs::directory_iterator(pred / "export/gt"))
    fs::copy_file(e.path(), pred / "out" / e.path().filename());
  o.baseline = false;
  o.pred = pred / "out";
  auto perfect = evaluate_pairs(c, o);
  ASSERT_TRUE(perfect);
  EXPECT_TRUE(perfect->missing.empty());
  EXPECT_NEAR(perfect->mean["ssim"].get<double>(), 1.0, 1e-9);
  EXPECT_GT(perfect->mean["psnr"].get<double>(), base->mean["psnr"].get<double>());
  fs::remove(pred / "out" / fs::directory_iterator(pred / "out")->path().filename());
  auto one_missing = evaluate_pairs(c, o);
  ASSERT_TRUE(one_missing);
  EXPECT_EQ(one_missing->missing.size(), 1u);
  fs::remove_all(pred);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

TEST(CatalogConcurrency, QueriesRunWhileTheDaemonWrites) {
  const auto root = std::filesystem::temp_directory_path() / ("flarerig-wal-" + std::to_string(::getpid()));
  std::filesystem::remove_all(root);
  auto writer = Catalog::open(root);
  ASSERT_TRUE(writer);
  auto session = writer->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  ASSERT_TRUE(session);
  auto tx = Transaction::begin(writer->db());  // a capture transaction is open (BEGIN IMMEDIATE)...
  ASSERT_TRUE(tx);
  ASSERT_TRUE(writer->add_scene(*session, 0, "in flight"));
  auto reader = Catalog::open_read_only(root);  // ...and a user queries at the same time
  ASSERT_TRUE(reader);
  const auto t0 = std::chrono::steady_clock::now();
  auto sessions = query_sessions(*reader);
  ASSERT_TRUE(sessions) << sessions.error().message;
  EXPECT_EQ(sessions->rows.size(), 1u);
  EXPECT_EQ(*reader->db().query_int("SELECT count(*) FROM scene"), 0)
      << "the reader sees the last commit, not the open transaction";
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1))
      << "WAL: the reader is not blocked by the writer";
  ASSERT_TRUE(tx->commit());
  EXPECT_EQ(*reader->db().query_int("SELECT count(*) FROM scene"), 1);
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace flarerig
