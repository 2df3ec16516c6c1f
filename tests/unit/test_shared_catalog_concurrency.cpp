// Four sim rigs (four dataset roots made by scripted sim sessions) sync into one PostgreSQL catalogue at
// once, one row per transaction so their writes interleave, while two readers query pairs across rigs:
// no row lost or duplicated, and every pair a reader ever saw resolves to files with the catalogued hash.
#include <atomic>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "daemon/catalog/pg/rig_identity.h"
#include "daemon/catalog/pg/shared_queries.h"
#include "daemon/catalog/pg/shared_sync.h"
#include "drivers/core/sha256.h"
#include "tests/support/pg_server.h"
#include "tests/unit/sim_dataset.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

std::pair<std::string, std::int64_t> key_of(const nlohmann::json& pair_row) {
  return {pair_row["rig_uid"].get<std::string>(), pair_row["pair_id"].get<std::int64_t>()};
}

TEST(SharedCatalogConcurrency, FourRigsSyncAtOnceWhileReadersQuery) {
  auto server = test::PgServer::start();
  ASSERT_TRUE(server) << server.error().message;
  const fs::path dir = fs::temp_directory_path() / ("flarerig-four-rigs-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const char* faults[] = {"", "bump@3", "", "bump@5"};
  std::vector<fs::path> roots;
  for (int i = 0; i < 4; ++i) {
    roots.push_back(dir / ("rig-" + std::to_string(i)));
    ASSERT_TRUE(make_sim_dataset(roots.back(), faults[i]));
  }
  const std::string url = server->url();
  ASSERT_TRUE(shared::SharedCatalog::open(url));  // the schema exists before the readers start

  std::atomic<int> syncing{4};
  std::atomic<bool> failed{false};
  std::mutex seen_mutex;
  std::map<std::pair<std::string, std::int64_t>, nlohmann::json> seen;  // (rig, pair id) -> the row a reader got
  std::atomic<int> reads{0};
  auto reader = [&] {
    auto s = shared::SharedCatalog::open(url);
    if (!s) {
      failed = true;
      return;
    }
    PairFilter all;
    all.verdict = "all";
    size_t last = 0;
    while (syncing > 0) {
      auto t = shared::query_shared_pairs(*s, all);
      if (!t) {
        failed = true;
        return;
      }
      auto rows = table_to_json(*t);
      std::set<std::pair<std::string, std::int64_t>> keys;
      for (const auto& r : rows) keys.insert(key_of(r));
      if (keys.size() != rows.size() || rows.size() < last) {
        failed = true;
        return;
      }  // a duplicate, or a row went away
      last = rows.size();
      std::lock_guard lock(seen_mutex);
      for (const auto& r : rows) seen[key_of(r)] = r;
      ++reads;
    }
  };
  std::vector<std::thread> threads;
  std::vector<Result<shared::SyncReport>> reports(4, fail(ErrorCode::Internal, "not run"));
  threads.emplace_back(reader);
  threads.emplace_back(reader);
  for (int i = 0; i < 4; ++i)
    threads.emplace_back([&, i] {
      auto cat = Catalog::open_read_only(roots[i]);
      auto s = shared::SharedCatalog::open(url);
      if (cat && s) {
        shared::SyncOptions o;
        o.batch_keys = 1;
        reports[i] = shared::sync_catalog(*cat, *s, o);
      }
      --syncing;
    });
  for (auto& t : threads) t.join();
  ASSERT_FALSE(failed) << "a reader saw a duplicate or a vanishing row, or could not query";
  EXPECT_GT(reads.load(), 1);

  auto s = *shared::SharedCatalog::open(url);
  std::int64_t pairs_total = 0;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(reports[i]) << reports[i].error().message;
    auto cat = *Catalog::open_read_only(roots[i]);
    const std::string uid = *shared::rig_uid(cat);
    for (const char* t : {"session", "scene", "degradation", "capture", "light_source", "pair", "event"}) {
      auto counted = s.query("counting", "SELECT count(*) FROM " + std::string(t) + " WHERE rig_uid = $1::uuid", {uid});
      ASSERT_TRUE(counted) << counted.error().message;
      EXPECT_EQ(counted->integer(0, 0), *cat.db().query_int(std::string("SELECT count(*) FROM ") + t))
          << "rig " << i << " " << t;
    }
    pairs_total += *cat.db().query_int("SELECT count(*) FROM pair");
  }
  PairFilter all;
  all.verdict = "all";
  auto final_pairs = table_to_json(*shared::query_shared_pairs(s, all));
  EXPECT_EQ(static_cast<std::int64_t>(final_pairs.size()), pairs_total);
  // Every pair, the final ones and every one a reader saw mid-sync, names files that exist with their hash.
  for (const auto& r : final_pairs) seen[key_of(r)] = r;
  for (const auto& [key, r] : seen) {
    const fs::path root = r["rig_root"].get<std::string>();
    EXPECT_EQ(*sha256_file(root / r["gt_path"].get<std::string>()), r["gt_sha256"]);
    EXPECT_EQ(*sha256_file(root / r["flare_path"].get<std::string>()), r["flare_sha256"]);
  }
  EXPECT_EQ(static_cast<std::int64_t>(seen.size()), pairs_total)
      << "readers saw no pair that is not in the final catalogue";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace flarerig
