// Catalogue: migrations from 0, pragmas, constraints, append-only event log, transactions; every test on
// both engines: catalog.sqlite in a dataset root, and a rig's catalogue on a real PostgreSQL server
// (Debian's postgresql-15, started here: tests/support/pg_server.h).
#include <atomic>
#include <chrono>
#include <filesystem>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "daemon/catalog/catalog.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/migrations.h"
#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/pg/shared_schema.h"
#include "tests/support/pg_server.h"

namespace flarerig {
namespace {

enum class Engine { Sqlite, Postgres };

class CatalogTest : public ::testing::TestWithParam<Engine> {
 protected:
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  void SetUp() override {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    name = std::regex_replace(name, std::regex("[^A-Za-z0-9]"), "_");
    root_ = std::filesystem::temp_directory_path() / ("flarerig-cat-" + std::to_string(::getpid()) + "-" + name);
    std::filesystem::remove_all(root_);
    where_.root = root_;
    if (pg()) {
      if (!server_) {
        auto s = test::PgServer::start();
        ASSERT_TRUE(s) << s.error().message;
        server_ = new test::PgServer(std::move(*s));
      }
      auto url = server_->create_database("t_" + name);
      ASSERT_TRUE(url) << url.error().message;
      where_.url = *url;
    }
    auto c = open_catalog(where_);
    ASSERT_TRUE(c) << c.error().message;
    cat_.emplace(std::move(*c));
  }
  void TearDown() override {
    cat_.reset();
    std::filesystem::remove_all(root_);
  }
  bool pg() const { return GetParam() == Engine::Postgres; }

  CaptureRow capture(RowId scene, std::optional<RowId> deg, const std::string& kind, const std::string& path) {
    CaptureRow r;
    r.scene_id = scene;
    r.degradation_id = deg;
    r.kind = kind;
    r.path = path;
    r.sha256 = std::string(64, 'a');
    r.bytes = 10;
    r.width = 4;
    r.height = 4;
    r.captured_at = utc_now_iso8601();
    return r;
  }

  static test::PgServer* server_;
  std::filesystem::path root_;
  CatalogLocation where_;
  std::optional<Catalog> cat_;
};
test::PgServer* CatalogTest::server_ = nullptr;

INSTANTIATE_TEST_SUITE_P(Engines, CatalogTest, ::testing::Values(Engine::Sqlite, Engine::Postgres),
                         [](const auto& info) { return info.param == Engine::Sqlite ? "Sqlite" : "Postgres"; });

TEST_P(CatalogTest, MigratesFromZeroAndReopensTheSameCatalogue) {
  auto& db = cat_->db();
  auto uid = shared::rig_uid(*cat_);
  ASSERT_TRUE(uid) << uid.error().message;
  EXPECT_EQ(uid->size(), 36u);
  if (pg()) {
    EXPECT_EQ(*db.query_int("SELECT max(version) FROM flarerig_schema"), shared::shared_schema_version());
    ASSERT_TRUE(cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt));
    cat_.reset();
    auto again = open_catalog(where_);
    ASSERT_TRUE(again) << again.error().message;
    EXPECT_EQ(*again->db().query_int("SELECT count(*) FROM session"), 1);
    EXPECT_EQ(*shared::rig_uid(*again), *uid) << "the root keeps its rig identity";
    return;
  }
  EXPECT_EQ(*db.query_int("PRAGMA user_version"), embedded_migrations().back().version);
  EXPECT_EQ(*db.query_int("PRAGMA application_id"), kCatalogApplicationId);
  EXPECT_EQ(*db.query_int("PRAGMA foreign_keys"), 1);
  {
    auto mode = db.prepare("PRAGMA journal_mode");
    ASSERT_TRUE(mode);
    ASSERT_TRUE(*mode->step());
    EXPECT_EQ(mode->column_text(0), "wal");
  }  // a live read statement would hold the implicit transaction open
  // Re-opening applies nothing and keeps the data.
  ASSERT_TRUE(cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt));
  cat_.reset();
  auto again = Catalog::open(root_);
  ASSERT_TRUE(again);
  EXPECT_EQ(*again->db().query_int("SELECT count(*) FROM session"), 1);
}

TEST_P(CatalogTest, RefusesANewerSchemaAndForeignFiles) {
  ASSERT_TRUE(cat_->db().exec(pg() ? "INSERT INTO flarerig_schema(version, name) VALUES (999, 'from the future')"
                                   : "PRAGMA user_version = 999"));
  cat_.reset();
  auto newer = open_catalog(where_);
  ASSERT_FALSE(newer);
  EXPECT_NE(newer.error().message.find("newer"), std::string::npos) << newer.error().message;
  if (pg()) return;  // a foreign file is SQLite's case; a foreign URL is below

  auto other = root_ / "other";
  std::filesystem::create_directories(other);
  {
    auto db = Database::open(other / Catalog::kFileName);
    ASSERT_TRUE(db);
    ASSERT_TRUE(db->exec("CREATE TABLE t(x)"));
  }
  auto foreign = Catalog::open(other);
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.error().message.find("not a flarerig catalogue"), std::string::npos);
}

TEST_P(CatalogTest, ConstraintViolationsAreRejected) {
  auto session = cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  ASSERT_TRUE(session);
  EXPECT_FALSE(cat_->create_session("", "", "{}", std::nullopt, std::nullopt)) << "operator is required";
  auto scene = cat_->add_scene(*session, 0, "");
  ASSERT_TRUE(scene);
  EXPECT_FALSE(cat_->add_scene(*session, 0, "")) << "scene index unique per session";
  EXPECT_FALSE(cat_->add_scene(4242, 0, "")) << "foreign key";
  EXPECT_FALSE(cat_->add_degradation(*scene, 0, "jam", "")) << "unknown degradation kind";
  auto deg = cat_->add_degradation(*scene, 0, "oil", "thumb smear");
  ASSERT_TRUE(deg);

  EXPECT_FALSE(cat_->insert_capture(capture(*scene, std::nullopt, "flare", "a.png"))) << "flare needs a degradation";
  EXPECT_FALSE(cat_->insert_capture(capture(*scene, *deg, "gt", "a.png"))) << "gt has no degradation";
  EXPECT_FALSE(cat_->insert_capture(capture(*scene, std::nullopt, "gt", "../etc/passwd"))) << "no escaping the root";
  EXPECT_FALSE(cat_->insert_capture(capture(*scene, std::nullopt, "gt", "/abs.png"))) << "paths are relative";
  auto bad_hash = capture(*scene, std::nullopt, "gt", "b.png");
  bad_hash.sha256 = "abc";
  EXPECT_FALSE(cat_->insert_capture(bad_hash));

  auto gt = cat_->insert_capture(capture(*scene, std::nullopt, "gt", "gt.png"));
  auto f1 = cat_->insert_capture(capture(*scene, *deg, "flare", "f1.png"));
  auto f2 = cat_->insert_capture(capture(*scene, *deg, "flare", "f2.png"));
  ASSERT_TRUE(gt && f1 && f2);
  EXPECT_FALSE(cat_->insert_capture(capture(*scene, std::nullopt, "gt", "gt.png"))) << "paths are unique";
  PairRow p{*gt, *f1, 0.01, 0.02, 0, 0.9, false, true, "accepted", "", ""};
  ASSERT_TRUE(cat_->insert_pair(p));
  p.flare_capture_id = *f2;
  ASSERT_TRUE(cat_->insert_pair(p)) << "one GT, many flare shots";
  EXPECT_FALSE(cat_->insert_pair(p)) << "a flare shot pairs once";
  PairRow swapped{*f1, *gt, 0, 0, 0, 0.9, false, true, "accepted", "", ""};
  EXPECT_FALSE(cat_->insert_pair(swapped)) << "gt/flare kinds enforced";
  PairRow verdict{*gt, *f2, 0, 0, 0, 0.9, false, true, "maybe", "", ""};
  EXPECT_FALSE(cat_->insert_pair(verdict));
}

TEST_P(CatalogTest, EventLogIsAppendOnly) {
  auto e = cat_->append_event(std::nullopt, "hello", "{}");
  ASSERT_TRUE(e);
  EXPECT_FALSE(cat_->db().exec("UPDATE event SET kind = 'x'"));
  EXPECT_FALSE(cat_->db().exec("DELETE FROM event"));
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM event"), 1);
}

TEST_P(CatalogTest, TransactionRollsBackUnlessCommitted) {
  {
    auto tx = Transaction::begin(cat_->db());
    ASSERT_TRUE(tx);
    ASSERT_TRUE(cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt));
  }
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM session"), 0);
  {
    auto tx = Transaction::begin(cat_->db());
    ASSERT_TRUE(cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt));
    ASSERT_TRUE(tx->commit());
  }
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM session"), 1);
}

TEST_P(CatalogTest, ReadOnlyOpenRefusesWrites) {
  cat_.reset();
  auto ro = open_catalog_read_only(where_);
  ASSERT_TRUE(ro) << ro.error().message;
  auto w = ro->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::BadInput) << w.error().message;
  auto elsewhere = where_;
  elsewhere.root = root_ / "nowhere";
  auto missing = open_catalog_read_only(elsewhere);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound) << missing.error().message;
}

TEST_P(CatalogTest, StatsCountByKindAndVerdict) {
  auto session = cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  auto scene = cat_->add_scene(*session, 0, "");
  auto deg = cat_->add_degradation(*scene, 0, "dust", "");
  auto gt = cat_->insert_capture(capture(*scene, std::nullopt, "gt", "gt.png"));
  auto f1 = cat_->insert_capture(capture(*scene, *deg, "flare", "f1.png"));
  ASSERT_TRUE(cat_->insert_pair({*gt, *f1, 3, 0, 0, 0.9, false, true, "rejected", "moved", ""}));
  auto s = cat_->stats();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->sessions, 1);
  EXPECT_EQ(s->captures_by_kind["gt"], 1);
  EXPECT_EQ(s->captures_by_kind["flare"], 1);
  EXPECT_EQ(s->captures_by_kind["psf"], 0);
  EXPECT_EQ(s->pairs_rejected, 1);
  EXPECT_EQ(s->pairs_accepted, 0);
  EXPECT_EQ(s->pairs_by_degradation["dust"], 1);
  EXPECT_EQ(s->bytes, 20);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

TEST(CatalogUpgrade, AnOlderCatalogueIsMigratedByAWriterAndExplainedToAReader) {
  const auto root = std::filesystem::temp_directory_path() / ("flarerig-upgrade-" + std::to_string(::getpid()));
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  {
    // A catalogue as an older flarerig left it: only the first two migrations.
    auto db = Database::open(root / Catalog::kFileName);
    ASSERT_TRUE(db);
    const auto& all = embedded_migrations();
    ASSERT_GE(all.size(), 3u);
    ASSERT_TRUE(migrate(*db, std::vector<Migration>(all.begin(), all.begin() + 2)));
    ASSERT_TRUE(db->exec("INSERT INTO session(operator, started_at) VALUES ('old', '2026-01-01T00:00:00Z')"));
  }
  auto reader = Catalog::open_read_only(root);
  ASSERT_FALSE(reader);
  EXPECT_NE(reader.error().message.find("catalog migrate"), std::string::npos) << reader.error().message;
  {
    auto writer = Catalog::open(root);
    ASSERT_TRUE(writer) << writer.error().message;
    EXPECT_EQ(*writer->db().query_int("PRAGMA user_version"), embedded_migrations().back().version);
    EXPECT_EQ(*writer->db().query_int("SELECT count(*) FROM session WHERE operator = 'old'"), 1)
        << "data survives the upgrade";
  }
  EXPECT_TRUE(Catalog::open_read_only(root));
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// What only a server has: other rigs beside this one, and a server that goes away and comes back.
class PostgresCatalogTest : public CatalogTest {};
INSTANTIATE_TEST_SUITE_P(Engines, PostgresCatalogTest, ::testing::Values(Engine::Postgres),
                         [](const auto&) { return std::string("Postgres"); });

TEST_P(PostgresCatalogTest, RigsOnOneServerSeeOnlyTheirOwnRowsAndTheLabSeesAll) {
  auto other_where = where_;
  other_where.root = root_ / "rig-b";
  auto b = open_catalog(other_where);
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_NE(*shared::rig_uid(*b), *shared::rig_uid(*cat_));
  auto sa = cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  auto sb = b->create_session("ben", "", "{}", std::nullopt, std::nullopt);
  auto sb2 = b->create_session("ben", "", "{}", std::nullopt, std::nullopt);
  ASSERT_TRUE(sa && sb && sb2);
  EXPECT_EQ(*sa, 1) << "each rig numbers its own rows, as its SQLite catalogue would";
  EXPECT_EQ(*sb, 1);
  EXPECT_EQ(*sb2, 2);
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM session"), 1);
  EXPECT_EQ(*b->db().query_int("SELECT count(*) FROM session"), 2);
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM public.session"), 3)
      << "the shared tables hold every rig's rows";
  EXPECT_FALSE(cat_->add_scene(*sb2, 0, "")) << "rig a cannot hang a scene on rig b's session 2";
  // A rig's view cannot write another rig's uid.
  auto foreign =
      cat_->db().prepare("INSERT INTO event(at, kind, rig_uid) VALUES ('2026-01-01T00:00:00Z', 'x', ?1::uuid)");
  ASSERT_TRUE(foreign);
  foreign->bind(1, *shared::rig_uid(*b));
  EXPECT_FALSE(foreign->run());
}

TEST_P(PostgresCatalogTest, AServerRestartIsSurvivedAndATransactionItCutCommitsNothing) {
  auto session = cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  ASSERT_TRUE(session);
  // Outside a transaction: the statement that meets the dead connection fails (retryable), the next one
  // reconnects, with the rig's search_path again.
  ASSERT_TRUE(server_->crash());
  ASSERT_TRUE(server_->restart());
  auto first = cat_->db().query_int("SELECT count(*) FROM session");
  if (!first) {
    EXPECT_EQ(first.error().code, ErrorCode::Disconnected) << first.error().message;
    EXPECT_TRUE(first.error().retryable);
  }
  auto again = cat_->db().query_int("SELECT count(*) FROM session");
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(*again, 1) << "the committed session survived the crash, and the view is the rig's";
  // Inside one: everything after the loss fails, the COMMIT too, and nothing of it is on the server.
  {
    auto tx = Transaction::begin(cat_->db());
    ASSERT_TRUE(tx);
    ASSERT_TRUE(cat_->add_scene(*session, 0, ""));
    ASSERT_TRUE(server_->crash());
    ASSERT_TRUE(server_->restart());
    EXPECT_FALSE(cat_->add_scene(*session, 1, "")) << "the connection is gone";
    auto later = cat_->add_scene(*session, 2, "");
    ASSERT_FALSE(later) << "reconnected, but this transaction is lost: no statement may run outside it";
    EXPECT_NE(later.error().message.find("lost inside a transaction"), std::string::npos) << later.error().message;
    auto committed = tx->commit();
    ASSERT_FALSE(committed);
    EXPECT_NE(committed.error().message.find("nothing of it was committed"), std::string::npos)
        << committed.error().message;
  }
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM scene"), 0);
  EXPECT_TRUE(cat_->add_scene(*session, 0, "")) << "after the rollback the connection works";
}

TEST_P(PostgresCatalogTest, ATransactionCutByAServerCrashRollsBackAndTheNextOneWorks) {
  auto session = cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  ASSERT_TRUE(session);
  {
    auto tx = Transaction::begin(cat_->db());
    ASSERT_TRUE(tx);
    ASSERT_TRUE(cat_->add_scene(*session, 0, ""));
    ASSERT_TRUE(server_->crash());
    ASSERT_TRUE(server_->restart());
    EXPECT_FALSE(cat_->add_scene(*session, 1, ""));
  }  // the caller gives up: its Transaction rolls back on the way out, as after any failed step
  auto next = Transaction::begin(cat_->db());
  ASSERT_TRUE(next) << next.error().message;
  ASSERT_TRUE(cat_->add_scene(*session, 0, ""));
  ASSERT_TRUE(next->commit());
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM scene"), 1);
}

TEST_P(PostgresCatalogTest, OneWriterOfARigAtATimeAsSqlitesBeginImmediate) {
  auto second = open_catalog(where_);  // the daemon and a CLI command on the same rig
  ASSERT_TRUE(second) << second.error().message;
  auto first = Transaction::begin(cat_->db());
  ASSERT_TRUE(first);
  std::atomic<bool> began{false};
  std::thread other([&] {
    auto tx = Transaction::begin(second->db());
    began = static_cast<bool>(tx);
    if (tx) (void)tx->commit();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  EXPECT_FALSE(began) << "the second writer waits for the first";
  ASSERT_TRUE(first->commit());
  other.join();
  EXPECT_TRUE(began);
  EXPECT_FALSE(cat_->db().exec("COMMIT")) << "no COMMIT outside a transaction";
  auto outer = Transaction::begin(cat_->db());
  ASSERT_TRUE(outer);
  EXPECT_FALSE(Transaction::begin(cat_->db())) << "transactions do not nest";
}

TEST_P(CatalogTest, AFailedStatementLeavesNothingOfItsTransaction) {
  auto session = cat_->create_session("ana", "", "{}", std::nullopt, std::nullopt);
  ASSERT_TRUE(session);
  {
    auto tx = Transaction::begin(cat_->db());
    ASSERT_TRUE(tx);
    ASSERT_TRUE(cat_->add_scene(*session, 0, ""));
    EXPECT_FALSE(cat_->add_scene(*session, 0, "")) << "index unique per session";
    auto committed = tx->commit();
    if (pg()) {
      // PostgreSQL aborts the whole transaction at the first error; its COMMIT is a ROLLBACK, reported as one.
      ASSERT_FALSE(committed);
      EXPECT_NE(committed.error().message.find("nothing was committed"), std::string::npos)
          << committed.error().message;
    } else {
      ASSERT_TRUE(committed) << "SQLite undoes only the failed statement";
    }
  }
  EXPECT_EQ(*cat_->db().query_int("SELECT count(*) FROM scene"), pg() ? 0 : 1);
}

}  // namespace
}  // namespace flarerig
