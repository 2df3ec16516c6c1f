// The shared (lab) catalogue on a real PostgreSQL server: the integrity rules of schema/*.sql hold there
// too, sync pushes everything once (idempotent, status changes carried, rigs never collide, resumes after
// the server dies mid-sync), pair queries answer as on SQLite, files are copied and verified.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "daemon/catalog/pg/file_copy.h"
#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/pg/shared_queries.h"
#include "daemon/catalog/pg/shared_schema.h"
#include "daemon/catalog/pg/shared_stats.h"
#include "daemon/catalog/pg/shared_sync.h"
#include "daemon/catalog/progress.h"
#include "daemon/catalog/reflective_pair_store.h"
#include "daemon/dataset/export_shared.h"
#include "drivers/core/sha256.h"
#include "tests/support/pg_server.h"
#include "tests/unit/engine_rig.h"
#include "tests/unit/sim_dataset.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;
using shared::SharedCatalog;

const char* kSyncedTables[] = {"camera",       "session", "scene", "degradation",     "capture",
                               "light_source", "pair",    "event", "session_progress"};

std::int64_t pg_count(SharedCatalog& s, const std::string& table, const std::string& uid) {
  auto r = s.query("counting", "SELECT count(*) FROM \"" + table + "\" WHERE rig_uid = $1::uuid", {uid});
  EXPECT_TRUE(r) << r.error().message;
  return r ? r->integer(0, 0) : -1;
}

std::int64_t local_count(Catalog& c, const std::string& table) {
  return *c.db().query_int("SELECT count(*) FROM " + table);
}

class SharedCatalogTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto s = test::PgServer::start();
    ASSERT_TRUE(s) << s.error().message;
    server_ = new test::PgServer(std::move(*s));
    dir_ = fs::temp_directory_path() / ("flarerig-shared-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    ASSERT_TRUE(make_sim_dataset(dir_ / "rig-a", "bump@5"));
    ASSERT_TRUE(make_sim_dataset(dir_ / "rig-b", ""));
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(dir_);
  }
  // A fresh database per test, so no test sees another's rows.
  SharedCatalog fresh() {
    const std::string name = std::string("t_") + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    auto url = server_->create_database(name);
    EXPECT_TRUE(url) << url.error().message;
    url_ = *url;
    auto s = SharedCatalog::open(url_);
    EXPECT_TRUE(s) << s.error().message;
    return std::move(*s);
  }
  static test::PgServer* server_;
  static fs::path dir_;
  std::string url_;
};
test::PgServer* SharedCatalogTest::server_ = nullptr;
fs::path SharedCatalogTest::dir_;

TEST_F(SharedCatalogTest, SchemaIsVersionedAndAppliedOnce) {
  auto s = fresh();
  auto again = SharedCatalog::open(url_);
  ASSERT_TRUE(again) << again.error().message;
  auto n = again->query("counting", "SELECT count(*) FROM flarerig_schema");
  ASSERT_TRUE(n) << n.error().message;
  EXPECT_EQ(n->integer(0, 0), shared::shared_schema_version());
}

TEST_F(SharedCatalogTest, RefusesACatalogueFromANewerFlarerig) {
  auto s = fresh();
  ASSERT_TRUE(s.query("bump", "INSERT INTO flarerig_schema(version, name) VALUES (999, 'future')"));
  auto again = SharedCatalog::open(url_);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, ErrorCode::BadInput);
  EXPECT_NE(again.error().message.find("newer"), std::string::npos);
}

TEST_F(SharedCatalogTest, KeepsTheIntegrityRulesOfTheSqliteSchema) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  ASSERT_TRUE(shared::sync_catalog(a, s));
  const std::string uid = *shared::rig_uid(a);
  auto refused = [&](const std::string& sql) { return !s.query("probe", sql, {uid}); };
  EXPECT_TRUE(refused("UPDATE event SET kind = 'forged' WHERE rig_uid = $1::uuid")) << "append-only";
  EXPECT_TRUE(refused("DELETE FROM event WHERE rig_uid = $1::uuid")) << "append-only";
  EXPECT_TRUE(
      refused("INSERT INTO capture(rig_uid, id, kind, path, sha256, bytes, width, height, captured_at)"
              " VALUES ($1::uuid, 9001, 'gt', '/etc/passwd', repeat('a', 64), 1, 1, 1, 'x')"))
      << "absolute path";
  EXPECT_TRUE(
      refused("INSERT INTO capture(rig_uid, id, kind, path, sha256, bytes, width, height, captured_at)"
              " VALUES ($1::uuid, 9001, 'gt', 'a/../../b', repeat('a', 64), 1, 1, 1, 'x')"))
      << "..";
  EXPECT_TRUE(
      refused("INSERT INTO capture(rig_uid, id, kind, path, sha256, bytes, width, height, captured_at)"
              " VALUES ($1::uuid, 9001, 'flare', 'x.png', repeat('a', 64), 1, 1, 1, 'x')"))
      << "a flare names its degradation";
  EXPECT_TRUE(refused("INSERT INTO scene(rig_uid, id, session_id, idx) VALUES ($1::uuid, 9001, 424242, 0)"))
      << "foreign key";
  EXPECT_TRUE(
      refused("INSERT INTO pair(rig_uid, id, gt_capture_id, flare_capture_id, dx_px, dy_px, rotation_deg, confidence,"
              " scene_change, settings_match, verdict, checked_at) SELECT rig_uid, 9001, id, id, 0, 0, 0, 0.5, 0, 1, "
              "'accepted', 'x'"
              " FROM capture WHERE rig_uid = $1::uuid AND kind = 'gt' LIMIT 1"))
      << "a pair joins a gt to a flare";
  auto sensor = s.query("probe",
                        "INSERT INTO sensor_frame(rig_uid, capture_id, calibration_id, kind, idx) SELECT rig_uid, id, "
                        "1, 'dark', 0 FROM capture WHERE rig_uid = $1::uuid AND kind = 'gt' LIMIT 1",
                        {uid});
  ASSERT_FALSE(sensor) << "a sensor frame is a capture of its own kind";
  EXPECT_NE(sensor.error().message.find("sensor frame"), std::string::npos) << sensor.error().message;
  EXPECT_FALSE(refused("SELECT count(*) FROM event WHERE rig_uid = $1::uuid")) << "the probe itself works";
}

TEST_F(SharedCatalogTest, SyncPushesEveryRowOnceAndARepeatWritesNothing) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  const std::string uid = *shared::rig_uid(a);
  auto first = shared::sync_catalog(a, s);
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first->captures_written, local_count(a, "capture"));
  for (const char* t : kSyncedTables) EXPECT_EQ(pg_count(s, t, uid), local_count(a, t)) << t;
  EXPECT_GT(local_count(a, "pair"), 0);
  auto second = shared::sync_catalog(a, s);
  ASSERT_TRUE(second) << second.error().message;
  EXPECT_EQ(second->rows_written, 0) << "nothing new, nothing changed";
  for (const char* t : kSyncedTables) EXPECT_EQ(pg_count(s, t, uid), local_count(a, t)) << t;
}

TEST_F(SharedCatalogTest, SyncCarriesWhatSqliteUpdatesInPlace) {
  auto s = fresh();
  const fs::path root = dir_ / "rig-status";
  fs::remove_all(root);
  fs::copy(dir_ / "rig-b", root, fs::copy_options::recursive);
  auto c = *Catalog::open(root);
  const std::string uid = *shared::rig_uid(c);
  ASSERT_TRUE(shared::sync_catalog(c, s));
  ASSERT_TRUE(mark_capture_missing(c, 2));
  auto r = shared::sync_catalog(c, s);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->tables["capture_status"].written, 1);
  EXPECT_EQ(r->rows_written, 1);
  auto status = s.query("reading", "SELECT status FROM capture WHERE rig_uid = $1::uuid AND id = 2", {uid});
  ASSERT_TRUE(status) << status.error().message;
  EXPECT_EQ(status->text(0, 0), "missing");
}

TEST_F(SharedCatalogTest, ACopiedDatasetRootIsNotASecondRig) {
  auto s = fresh();
  const fs::path copy = dir_ / "rig-a-copy";
  fs::remove_all(copy);
  fs::copy(dir_ / "rig-a", copy, fs::copy_options::recursive);
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  auto b = *Catalog::open_read_only(copy);
  ASSERT_EQ(*shared::rig_uid(a), *shared::rig_uid(b));
  ASSERT_TRUE(shared::sync_catalog(a, s));
  auto r = shared::sync_catalog(b, s);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::BadInput);
  EXPECT_NE(r.error().message.find("--moved"), std::string::npos) << r.error().message;
  shared::SyncOptions moved;
  moved.moved = true;
  ASSERT_TRUE(shared::sync_catalog(b, s, moved));
  auto root = s.query("reading", "SELECT root FROM rig_root WHERE rig_uid = $1::uuid", {*shared::rig_uid(a)});
  ASSERT_TRUE(root) << root.error().message;
  EXPECT_EQ(root->text(0, 0), fs::weakly_canonical(copy).string());
}

TEST_F(SharedCatalogTest, TwoRigsWithTheSameLocalIdsStayApart) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  auto b = *Catalog::open_read_only(dir_ / "rig-b");
  ASSERT_NE(*shared::rig_uid(a), *shared::rig_uid(b));
  ASSERT_TRUE(shared::sync_catalog(a, s));
  ASSERT_TRUE(shared::sync_catalog(b, s));
  PairFilter all;
  all.verdict = "all";
  auto both = shared::query_shared_pairs(s, all);
  ASSERT_TRUE(both) << both.error().message;
  EXPECT_EQ(static_cast<std::int64_t>(both->rows.size()), local_count(a, "pair") + local_count(b, "pair"));
  auto only_b = shared::query_shared_pairs(s, all, *shared::rig_uid(b));
  ASSERT_TRUE(only_b);
  EXPECT_EQ(static_cast<std::int64_t>(only_b->rows.size()), local_count(b, "pair"));
  auto by_root = shared::query_shared_pairs(s, all, fs::weakly_canonical(dir_ / "rig-a").string());
  ASSERT_TRUE(by_root);
  EXPECT_EQ(static_cast<std::int64_t>(by_root->rows.size()), local_count(a, "pair"));
}

void expect_same_stats(const CatalogStats& a, const CatalogStats& b, const std::string& what) {
  EXPECT_EQ(a.sessions, b.sessions) << what;
  EXPECT_EQ(a.scenes, b.scenes) << what;
  EXPECT_EQ(a.degradations, b.degradations) << what;
  EXPECT_EQ(a.pairs_accepted, b.pairs_accepted) << what;
  EXPECT_EQ(a.pairs_rejected, b.pairs_rejected) << what;
  EXPECT_EQ(a.bytes, b.bytes) << what;
  EXPECT_EQ(a.captures_by_kind, b.captures_by_kind) << what;
  EXPECT_EQ(a.pairs_by_degradation, b.pairs_by_degradation) << what;
}

// `catalog stats --catalog`: each rig's row is what its own catalogue counts; the total is their sum; a rig
// asked for by root selects it alone; an unknown one is NotFound naming the rigs there are.
TEST_F(SharedCatalogTest, StatsPerRigAreEachRigsOwnAndSumToTheTotal) {
  auto s = fresh();
  auto none = shared::shared_stats(s);
  ASSERT_TRUE(none) << none.error().message;
  EXPECT_TRUE(none->rigs.empty());
  EXPECT_EQ(none->total.pairs_accepted, 0);
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  auto b = *Catalog::open_read_only(dir_ / "rig-b");
  ASSERT_TRUE(shared::sync_catalog(a, s));
  ASSERT_TRUE(shared::sync_catalog(b, s));
  auto st = shared::shared_stats(s);
  ASSERT_TRUE(st) << st.error().message;
  ASSERT_EQ(st->rigs.size(), 2u);
  CatalogStats sum;
  for (Catalog* c : {&a, &b}) {
    const std::string uid = *shared::rig_uid(*c);
    auto local = c->stats();
    ASSERT_TRUE(local);
    const auto it = std::find_if(st->rigs.begin(), st->rigs.end(), [&](const auto& r) { return r.rig_uid == uid; });
    ASSERT_NE(it, st->rigs.end()) << uid;
    expect_same_stats(it->stats, *local, "rig " + uid);
    EXPECT_EQ(it->root, fs::weakly_canonical(c->root()).string());
    EXPECT_FALSE(it->last_synced_at.empty());
    sum.sessions += local->sessions;
    sum.pairs_accepted += local->pairs_accepted;
    sum.pairs_rejected += local->pairs_rejected;
    sum.bytes += local->bytes;
  }
  EXPECT_GT(st->total.pairs_accepted, 0);
  EXPECT_EQ(st->total.sessions, sum.sessions);
  EXPECT_EQ(st->total.pairs_accepted, sum.pairs_accepted);
  EXPECT_EQ(st->total.pairs_rejected, sum.pairs_rejected);
  EXPECT_EQ(st->total.bytes, sum.bytes);
  auto only_a = shared::shared_stats(s, fs::weakly_canonical(dir_ / "rig-a").string());
  ASSERT_TRUE(only_a) << only_a.error().message;
  ASSERT_EQ(only_a->rigs.size(), 1u);
  EXPECT_EQ(only_a->rigs[0].rig_uid, *shared::rig_uid(a));
  auto unknown = shared::shared_stats(s, "no-such-rig");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::NotFound);
  EXPECT_NE(unknown.error().message.find("rig-b"), std::string::npos) << unknown.error().message;
}

// The same filters on SQLite and on the shared catalogue select the same pairs, with the same numbers.
TEST_F(SharedCatalogTest, PairQueriesAnswerAsOnSqlite) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  auto b = *Catalog::open_read_only(dir_ / "rig-b");
  ASSERT_TRUE(shared::sync_catalog(a, s));
  ASSERT_TRUE(shared::sync_catalog(b, s));
  const std::string uid = *shared::rig_uid(a);
  std::vector<PairFilter> filters(7);
  filters[1].verdict = "all";
  filters[2].verdict = "rejected";
  filters[3].degradation = "oil";
  filters[4].verdict = "all";
  filters[4].min_light_sources = 1;
  filters[4].sort = "shift";
  filters[4].descending = true;
  filters[5].since = "2000-01-01";
  filters[5].until = "2100-01-01";
  filters[5].max_shift_px = 0.25;
  filters[6].verdict = "all";
  filters[6].since = "2100-01-01";
  for (size_t i = 0; i < filters.size(); ++i) {
    auto local = query_pairs(a, filters[i]);
    auto remote = shared::query_shared_pairs(s, filters[i], uid);
    ASSERT_TRUE(local && remote) << i;
    auto lj = table_to_json(*local), rj = table_to_json(*remote);
    ASSERT_EQ(lj.size(), rj.size()) << "filter " << i;
    for (size_t k = 0; k < lj.size(); ++k) {
      for (const char* col : {"pair_id", "degradation", "gt_path", "flare_path", "verdict", "light_sources",
                              "flare_sha256", "captured_at"})
        EXPECT_EQ(lj[k][col], rj[k][col]) << "filter " << i << " row " << k << " " << col;
      EXPECT_DOUBLE_EQ(lj[k]["shift_px"].get<double>(), rj[k]["shift_px"].get<double>());
      EXPECT_EQ(rj[k]["rig_uid"], uid);
    }
  }
  EXPECT_GT(query_pairs(a, filters[2])->rows.size(), 0u) << "the bump made a rejected pair to find";
}

// A rig catalogue big enough for many batches; the server is killed in the middle of the capture table.
// A sync holds its rig's advisory lock in its server session; a reconnect (a lost COMMIT reply is answered
// by a new session) drops it. Pinned, every later transaction fails instead of going on unlocked (review
// of #27: libpq reconnects by itself, where libpqxx used to end the sync).
TEST_F(SharedCatalogTest, APinnedSessionFailsEveryTransactionOnceTheConnectionIsReopened) {
  auto s = fresh();
  auto admin = SharedCatalog::open(url_);
  ASSERT_TRUE(admin) << admin.error().message;
  s.pin_session();
  auto pid = s.query("its pid", "SELECT pg_backend_pid()");
  ASSERT_TRUE(pid) << pid.error().message;
  auto killed = admin->query("terminating", "SELECT pg_terminate_backend($1::int)",
                             {pg::param(std::to_string(pid->integer(0, 0)))});
  ASSERT_TRUE(killed && killed->boolean(0, 0));
  (void)s.query("the first statement after", "SELECT 1");  // fails on the dead session (or reconnects)
  auto again = s.query("syncing", "SELECT 1");
  ASSERT_FALSE(again) << "a transaction ran on a new session, without what the old one held";
  EXPECT_EQ(again.error().code, ErrorCode::Disconnected);
  EXPECT_NE(again.error().message.find("re-opened"), std::string::npos) << again.error().message;
  s.unpin_session();
  EXPECT_TRUE(s.query("after the sync", "SELECT 1")) << "unpinned, the new session serves";
}

TEST_F(SharedCatalogTest, ResumesWhereACutSyncStoppedWithoutDuplicates) {
  auto s = fresh();
  const fs::path root = dir_ / "rig-big";
  fs::remove_all(root);
  {
    auto c = *Catalog::open(root);
    auto tx = Transaction::begin(c.db());
    auto session = *c.create_session("ana", "", "{}", std::nullopt, std::nullopt);
    for (int sc = 0; sc < 100; ++sc) {
      auto scene = *c.add_scene(session, sc, "");
      auto deg = *c.add_degradation(scene, 0, "oil", "");
      CaptureRow gt;
      gt.scene_id = scene;
      gt.kind = "gt";
      gt.path = "sessions/s0001/scene-" + std::to_string(sc) + "/gt-01.png";
      gt.sha256 = std::string(64, 'a');
      gt.bytes = gt.width = gt.height = 1;
      gt.captured_at = "2026-12-01T00:00:00Z";
      auto g = *c.insert_capture(gt);
      ASSERT_TRUE(c.insert_light_sources(g, std::vector<LightSourceRow>(3)));
      for (int k = 0; k < 19; ++k) {
        CaptureRow f = gt;
        f.kind = "flare";
        f.degradation_id = deg;
        f.seq = k;
        f.path = "sessions/s0001/scene-" + std::to_string(sc) + "/flare-" + std::to_string(k) + ".png";
        auto id = *c.insert_capture(f);
        ASSERT_TRUE(c.insert_pair({g, id, 0.01, 0.02, 0, 0.9, false, true, "accepted", "", "2026-12-01T00:00:00Z"}));
      }
    }
    ASSERT_TRUE(tx->commit());
  }
  auto c = *Catalog::open_read_only(root);
  const std::string uid = *shared::rig_uid(c);
  shared::SyncOptions o;
  o.batch_keys = 100;
  int batches = 0;
  auto cut = shared::sync_catalog(c, s, o, [&](const std::string& table, std::int64_t, std::int64_t) {
    if (table == "capture" && ++batches == 5) {
      ASSERT_TRUE(server_->crash());
    }
  });
  ASSERT_FALSE(cut);
  EXPECT_EQ(cut.error().code, ErrorCode::Disconnected) << cut.error().message;
  ASSERT_TRUE(server_->restart());
  auto s2 = SharedCatalog::open(url_);
  ASSERT_TRUE(s2) << s2.error().message;
  EXPECT_EQ(pg_count(*s2, "capture", uid), 500) << "the five committed batches survived the crash";
  auto resumed = shared::sync_catalog(c, *s2, o);
  ASSERT_TRUE(resumed) << resumed.error().message;
  EXPECT_EQ(resumed->tables["capture"].sent, 2000 - 500) << "started from the resume mark, not from the beginning";
  for (const char* t : kSyncedTables) EXPECT_EQ(pg_count(*s2, t, uid), local_count(c, t)) << t;
  auto paths = s2->query("counting", "SELECT count(DISTINCT path) FROM capture WHERE rig_uid = $1::uuid", {uid});
  ASSERT_TRUE(paths) << paths.error().message;
  EXPECT_EQ(paths->integer(0, 0), 2000);
}

TEST_F(SharedCatalogTest, FilesAreCopiedVerifiedAndNotCopiedTwice) {
  const fs::path root = dir_ / "rig-files";
  fs::remove_all(root);
  fs::copy(dir_ / "rig-b", root, fs::copy_options::recursive);
  auto c = *Catalog::open_read_only(root);
  const std::string uid = *shared::rig_uid(c);
  const fs::path dest = dir_ / "store";
  fs::remove_all(dest);
  auto r = shared::copy_files(c, uid, dest);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->failed.empty());
  EXPECT_EQ(r->copied, local_count(c, "capture"));
  auto st = c.db().prepare("SELECT path, sha256 FROM capture");
  while (*st->step()) {
    EXPECT_EQ(*sha256_file(dest / uid / st->column_text(0)), st->column_text(1));
  }
  auto again = shared::copy_files(c, uid, dest);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->copied, 0);
  EXPECT_EQ(again->present, local_count(c, "capture"));
  // A file altered under the rig's root is reported and never placed in the store.
  auto gt = c.db().prepare("SELECT path FROM capture WHERE kind = 'gt' LIMIT 1");
  ASSERT_TRUE(*gt->step());
  const std::string rel = gt->column_text(0);
  { std::ofstream(root / rel, std::ios::app) << "tampered"; }
  const fs::path dest2 = dir_ / "store2";
  fs::remove_all(dest2);
  auto bad = shared::copy_files(c, uid, dest2);
  ASSERT_TRUE(bad);
  ASSERT_EQ(bad->failed.size(), 1u);
  EXPECT_NE(bad->failed[0].find(rel), std::string::npos);
  EXPECT_FALSE(fs::exists(dest2 / uid / rel));
  EXPECT_EQ(bad->copied, local_count(c, "capture") - 1);
}

// `export --catalog`: every rig's accepted pairs in one export, named by rig so two rigs' session 1 never
// collide, the files hashed against the catalogue first — from the rigs' roots or from the --files store;
// a file changed or missing in the store stops the export with the pair, rig and path named.
TEST_F(SharedCatalogTest, ExportFromTheSharedCatalogueTakesEveryRigsPairsWithCheckedFiles) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  auto b = *Catalog::open_read_only(dir_ / "rig-b");
  ASSERT_TRUE(shared::sync_catalog(a, s));
  ASSERT_TRUE(shared::sync_catalog(b, s));
  const auto accepted =
      local_count(a, "pair WHERE verdict = 'accepted'") + local_count(b, "pair WHERE verdict = 'accepted'");
  ASSERT_GT(accepted, 2);
  shared::SharedExportOptions o;
  o.export_options.out = dir_ / "export-shared";
  o.export_options.copy = true;
  fs::remove_all(o.export_options.out);
  auto r = shared::export_shared_pairs(s, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->pairs, accepted);
  nlohmann::json manifest;
  std::ifstream(o.export_options.out / "manifest.json") >> manifest;
  EXPECT_EQ(manifest["source_rigs"].size(), 2u);
  std::set<std::string> names, prefixes;
  for (const auto& e : manifest["entries"]) {
    const std::string name = e["name"];
    names.insert(name);
    prefixes.insert(name.substr(0, 10));
    for (const auto& f : e["files"]) EXPECT_TRUE(fs::exists(o.export_options.out / f.get<std::string>())) << f;
  }
  EXPECT_EQ(static_cast<std::int64_t>(names.size()), accepted) << "names are unique across rigs";
  EXPECT_EQ(prefixes, (std::set<std::string>{"r" + shared::rig_uid(a)->substr(0, 8) + "_",
                                             "r" + shared::rig_uid(b)->substr(0, 8) + "_"}));

  // From a --files store: rig b's files only (--rig), one of them altered, then removed.
  const std::string uid = *shared::rig_uid(b);
  const fs::path store = dir_ / "export-store";
  fs::remove_all(store);
  auto copied = shared::copy_files(b, uid, store);
  ASSERT_TRUE(copied && copied->failed.empty());
  o.rig = uid;
  o.files = store;
  o.export_options.out = dir_ / "export-store-out";
  fs::remove_all(o.export_options.out);
  auto from_store = shared::export_shared_pairs(s, o);
  ASSERT_TRUE(from_store) << from_store.error().message;
  EXPECT_EQ(from_store->pairs, local_count(b, "pair WHERE verdict = 'accepted'"));
  auto gt = b.db().prepare(
      "SELECT g.path FROM pair p JOIN capture g ON g.id = p.gt_capture_id WHERE p.verdict = 'accepted' LIMIT 1");
  ASSERT_TRUE(*gt->step());
  const std::string rel = gt->column_text(0);
  { std::ofstream(store / uid / rel, std::ios::app) << "tampered"; }
  o.export_options.out = dir_ / "export-store-out2";
  auto changed = shared::export_shared_pairs(s, o);
  ASSERT_FALSE(changed);
  EXPECT_EQ(changed.error().code, ErrorCode::BadInput);
  EXPECT_NE(changed.error().message.find(rel), std::string::npos) << changed.error().message;
  EXPECT_NE(changed.error().message.find("changed after its sync"), std::string::npos) << changed.error().message;
  fs::remove(store / uid / rel);
  auto missing = shared::export_shared_pairs(s, o);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
  EXPECT_NE(missing.error().message.find("catalog sync --files"), std::string::npos) << missing.error().message;
  fs::remove_all(store);
  fs::remove_all(dir_ / "export-shared");
  fs::remove_all(dir_ / "export-store-out");
  fs::remove_all(dir_ / "export-store-out2");
}

// The PostgreSQL dialect is written by hand: a column or table added to schema/*.sql and not to
// daemon/catalog/pg/shared_schema.cpp (and the table list of shared_sync.cpp) fails here.
TEST_F(SharedCatalogTest, TheSharedSchemaHasEveryTableAndColumnOfTheSqliteOne) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  auto tables =
      a.db().prepare("SELECT name FROM sqlite_schema WHERE type = 'table' AND name <> 'rig_identity' ORDER BY name");
  int checked = 0;
  while (*tables->step()) {
    const std::string table = tables->column_text(0);
    std::set<std::string> local, remote;
    auto cols = a.db().prepare("SELECT name FROM pragma_table_xinfo(?1)");
    cols->bind(1, table);
    while (*cols->step()) local.insert(cols->column_text(0));
    auto names =
        s.query("reading", "SELECT column_name FROM information_schema.columns WHERE table_name = $1", {table});
    ASSERT_TRUE(names) << names.error().message;
    for (size_t i = 0; i < names->rows.size(); ++i) remote.insert(names->text(i, 0));
    remote.erase("rig_uid");
    EXPECT_EQ(local, remote) << "table " << table;
    ++checked;
  }
  EXPECT_GE(checked, 12);
}

// Every value of every synced row arrives as it is in the rig's catalogue.
TEST_F(SharedCatalogTest, SyncedRowsEqualTheRigsOwnValueForValue) {
  auto s = fresh();
  auto a = *Catalog::open_read_only(dir_ / "rig-a");
  ASSERT_TRUE(shared::sync_catalog(a, s));
  const std::string uid = *shared::rig_uid(a);
  for (const char* t : kSyncedTables) {
    auto local = run_sql(a, std::string("SELECT * FROM ") + t, std::chrono::seconds(10));
    ASSERT_TRUE(local) << local.error().message;
    auto rows = s.query("reading", "SELECT * FROM \"" + std::string(t) + "\" WHERE rig_uid = $1::uuid", {uid});
    ASSERT_TRUE(rows) << rows.error().message;
    auto remote = shared::to_table(*rows);
    ASSERT_EQ(local->rows.size(), remote.rows.size()) << t;
    auto lj = table_to_json(*local), rj = table_to_json(remote);
    auto key = [](const nlohmann::json& r) {
      if (r.contains("id")) return std::to_string(r["id"].get<std::int64_t>());
      if (r.contains("idx"))
        return std::to_string(r["capture_id"].get<std::int64_t>()) + "/" + std::to_string(r["idx"].get<std::int64_t>());
      return std::to_string(r["session_id"].get<std::int64_t>());
    };
    std::map<std::string, nlohmann::json> by_key;
    for (const auto& r : rj) by_key[key(r)] = r;
    for (const auto& r : lj) {
      const nlohmann::json& other = by_key[key(r)];
      for (const auto& [col, v] : r.items())
        EXPECT_EQ(v, other.contains(col) ? other[col] : nlohmann::json("(no such column)"))
            << t << "." << col << " " << key(r);
    }
  }
}

// A multi-view sequence and its reflective pair arrive with their rows; the shared trigger holds the rule
// that a reflective pair's reference is an accepted view of its sequence.
TEST_F(SharedCatalogTest, AReflectivePairSyncsAfterItsSequenceAndKeepsItsRule) {
  auto s = fresh();
  const fs::path root = dir_ / "rig-mv";
  EngineRig rig(root, "");
  MultiviewPlan plan;
  plan.operator_name = "ana";
  plan.views = 3;
  plan.slider = "sim";
  ASSERT_TRUE(rig.multiview(plan));
  rig.run_to_end();
  auto p = catalog_reflective_pair(rig.catalog(), 1, std::nullopt);
  ASSERT_TRUE(p) << p.error().describe();
  auto synced = shared::sync_catalog(rig.catalog(), s);
  ASSERT_TRUE(synced) << synced.error().message;
  const std::string uid = *shared::rig_uid(rig.catalog());
  for (const char* t : {"view_sequence", "view_capture", "reflective_pair"})
    EXPECT_EQ(pg_count(s, t, uid), local_count(rig.catalog(), t)) << t;
  {
    auto row = s.query(
        "reading",
        "SELECT view_idx, fused_path, fused_sha256, views_fused FROM reflective_pair WHERE rig_uid = $1::uuid", {uid});
    ASSERT_TRUE(row) << row.error().message;
    ASSERT_EQ(row->rows.size(), 1u);
    EXPECT_EQ(row->integer(0, 0), 1);
    EXPECT_EQ(row->text(0, 1), p->row.fused_path);
    EXPECT_EQ(row->text(0, 2), p->row.fused_sha256);
    EXPECT_EQ(row->integer(0, 3), 3);
  }
  auto wrong_view = s.query(
      "probe",
      "INSERT INTO reflective_pair(rig_uid, id, sequence_id, reference_capture_id, view_idx, fused_path, "
      "fused_sha256, support_path,"
      " support_sha256, report_path, report_sha256, views_fused, estimator, mean_support, unsupported_pixels, "
      "created_at)"
      " SELECT rig_uid, 9001, sequence_id, capture_id, view_idx + 1, 'fused/x.tiff', repeat('a', 64), 'fused/x.png', "
      "repeat('a', 64),"
      " 'fused/x.json', repeat('a', 64), 3, 'median', 2.5, 0, 'x' FROM view_capture WHERE rig_uid = $1::uuid AND "
      "view_idx = 0",
      {uid});
  ASSERT_FALSE(wrong_view) << "the reference is not view 1 of its sequence";
  EXPECT_NE(wrong_view.error().message.find("accepted view capture of its sequence"), std::string::npos)
      << wrong_view.error().message;
  auto again = shared::sync_catalog(rig.catalog(), s);
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(pg_count(s, "reflective_pair", uid), 1);
}

TEST_F(SharedCatalogTest, ANonPostgresUrlIsBadInput) {
  auto s = SharedCatalog::open("/tmp/catalog.sqlite");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::BadInput);
}

}  // namespace
}  // namespace flarerig
