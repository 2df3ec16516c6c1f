#include "bench/shared_catalog_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <random>

#include <fmt/format.h>
#include <unistd.h>

#include "daemon/catalog/catalog_location.h"
#include "daemon/catalog/pg/shared_queries.h"
#include "daemon/catalog/pg/shared_sync.h"
#include "daemon/catalog/queries.h"
#include "tests/support/pg_server.h"

namespace flarerig::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

const char* kKinds[] = {"oil", "dust", "fingerprint", "scratch", "other"};

// A rig catalogue the way a long campaign leaves it: scenes of one GT (0-12 light sources) and 4
// degradations x 25 flare shots with pairs; dates spread over a year. Returns the captures written.
std::int64_t generate(Catalog& cat, int flare_rows, std::mt19937_64& rng) {
  std::exponential_distribution<double> shift(1 / 0.04);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> sources(0, 12), kind(0, 4);
  auto session = cat.create_session("bench", "", "{}", std::nullopt, std::nullopt);
  int scene_idx = 0, written = 0;
  std::int64_t captures = 0;
  while (written < flare_rows) {
    auto tx = Transaction::begin(cat.db());
    for (int s = 0; s < 100 && written < flare_rows; ++s, ++scene_idx) {
      auto scene = cat.add_scene(*session, scene_idx, "");
      CaptureRow gt;
      gt.scene_id = *scene;
      gt.kind = "gt";
      gt.path = fmt::format("sessions/s0001/scene-{:05d}/gt-01.png", scene_idx);
      gt.sha256 = std::string(64, 'a');
      gt.bytes = 1;
      gt.width = 6000;
      gt.height = 4000;
      gt.captured_at = fmt::format("2026-{:02d}-{:02d}T12:00:00Z", 1 + (scene_idx / 28) % 12, 1 + scene_idx % 28);
      auto gt_id = cat.insert_capture(gt);
      ++captures;
      std::vector<LightSourceRow> ls(static_cast<size_t>(sources(rng)));
      (void)cat.insert_light_sources(*gt_id, ls);
      for (int d = 0; d < 4; ++d) {
        auto deg = cat.add_degradation(*scene, d, kKinds[kind(rng)], "");
        for (int k = 0; k < 25 && written < flare_rows; ++k, ++written, ++captures) {
          CaptureRow f = gt;
          f.kind = "flare";
          f.degradation_id = *deg;
          f.seq = k;
          f.path = fmt::format("sessions/s0001/scene-{:05d}/flare-d{:02d}-{:02d}.png", scene_idx, d + 1, k + 1);
          auto id = cat.insert_capture(f);
          const double dx = shift(rng) * (u(rng) < 0.5 ? -1 : 1) * (u(rng) < 0.02 ? 60 : 1),
                       dy = shift(rng) * (u(rng) < 0.5 ? -1 : 1);
          const double conf = std::clamp(0.9 - 0.3 * u(rng) * u(rng) - 0.05 * std::hypot(dx, dy), 0.0, 1.0);
          const bool ok = std::hypot(dx, dy) <= 0.25 && conf >= 0.3;
          (void)cat.insert_pair({*gt_id, *id, dx, dy, 0.0, conf, false, true, ok ? "accepted" : "rejected",
                                 ok ? "" : "camera moved", "2026-01-01T00:00:00Z"});
        }
      }
    }
    (void)tx->commit();
  }
  return captures;
}

struct Percentiles {
  double p50 = 0, p95 = 0;
  size_t rows = 0;
};

template <typename F>
Percentiles time_query(F run) {
  std::vector<double> t;
  size_t rows = 0;
  for (int i = 0; i < 20; ++i) {
    const auto t0 = Clock::now();
    rows = run();
    t.push_back(seconds_since(t0) * 1000);
  }
  std::sort(t.begin(), t.end());
  return {t[10], t[18], rows};
}

}  // namespace

void shared_catalog_bench(int flare_rows) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("flarerig-sharedbench-{}", ::getpid());
  fs::remove_all(dir);
  std::printf(
      "\n### Shared catalogue (PostgreSQL 15) beside SQLite: %d flare captures (+ GTs, pairs, light sources)\n\n",
      flare_rows);
  std::mt19937_64 rng(42);
  std::int64_t captures = 0;
  double sqlite_s = 0;
  {
    auto cat = Catalog::open(dir / "rig");
    const auto t0 = Clock::now();
    captures = generate(*cat, flare_rows, rng);
    sqlite_s = seconds_since(t0);
  }
  // A production-like server: fsync and synchronous commit on.
  test::PgServerOptions durable;
  durable.durable = true;
  auto server = test::PgServer::start(durable);
  if (!server) {
    std::printf("PostgreSQL server did not start: %s\n", server.error().message.c_str());
    return;
  }
  auto url = server->create_database("bench");
  auto shared = shared::SharedCatalog::open(*url);
  if (!shared) {
    std::printf("shared catalogue: %s\n", shared.error().message.c_str());
    return;
  }
  auto local = *Catalog::open_read_only(dir / "rig");
  const auto t0 = Clock::now();
  auto report = shared::sync_catalog(local, *shared);
  const double sync_s = seconds_since(t0);
  if (!report) {
    std::printf("sync failed: %s\n", report.error().message.c_str());
    return;
  }
  const auto t1 = Clock::now();
  auto again = shared::sync_catalog(local, *shared);
  const double again_s = seconds_since(t1);
  (void)shared->query("analyze", "ANALYZE");  // planner statistics only: the bench runs without them too

  // A rig whose catalogue is the server (flarerigd --catalog): the same generator through the same Catalog
  // API, on the rig views of a second database; then the same pair queries through the same code.
  auto direct_url = server->create_database("bench_direct");
  std::optional<Catalog> direct;
  double direct_s = 0;
  std::int64_t direct_captures = 0;
  if (direct_url) {
    auto opened = open_catalog({dir / "direct", *direct_url});
    if (opened) {
      direct.emplace(std::move(*opened));
      std::mt19937_64 rng2(42);
      const auto t2 = Clock::now();
      direct_captures = generate(*direct, flare_rows, rng2);
      direct_s = seconds_since(t2);
      (void)direct->db().exec("ANALYZE");
    } else {
      std::printf("rig catalogue on PostgreSQL: %s\n", opened.error().message.c_str());
    }
  }

  std::printf("| write path | captures | rows | s | captures/s | rows/s |\n|---|---:|---:|---:|---:|---:|\n");
  std::printf(
      "| SQLite: flarerig Catalog API (scene, degradation, GT + light sources, capture + pair rows), 10k-row "
      "transactions | %lld | | %.2f | %.0f | |\n",
      static_cast<long long>(captures), sqlite_s, static_cast<double>(captures) / sqlite_s);
  std::printf(
      "| PostgreSQL: `catalog sync` of that catalogue (2000-id JSON batches, one transaction each, fsync on) | %lld | "
      "%lld | %.2f | %.0f | %.0f |\n",
      static_cast<long long>(report->captures_written), static_cast<long long>(report->rows_written), sync_s,
      static_cast<double>(report->captures_written) / sync_s, static_cast<double>(report->rows_written) / sync_s);
  std::printf(
      "| PostgreSQL: the same sync again (nothing to write: every row read, resume marks at the end) | 0 | %lld | %.2f "
      "| | |\n",
      static_cast<long long>(again ? again->rows_written : -1), again_s);
  if (direct)
    std::printf(
        "| PostgreSQL: flarerig Catalog API on a rig's catalogue on the server (`--catalog`: rig views), 10k-row "
        "transactions, fsync on | %lld | | %.2f | %.0f | |\n",
        static_cast<long long>(direct_captures), direct_s, static_cast<double>(direct_captures) / direct_s);
  std::printf("\n");

  struct Q {
    const char* name;
    PairFilter f;
  };
  std::vector<Q> qs;
  PairFilter f;
  f.degradation = "oil";
  f.max_shift_px = 0.1;
  f.limit = 100;
  qs.push_back({"oil, |shift| <= 0.1, limit 100", f});
  f = {};
  f.min_confidence = 0.85;
  f.sort = "confidence";
  f.descending = true;
  f.limit = 50;
  qs.push_back({"confidence >= 0.85, sorted by confidence desc, limit 50", f});
  f = {};
  f.verdict = "rejected";
  f.limit = 100;
  qs.push_back({"rejected, limit 100", f});
  f = {};
  f.since = "2026-03-01";
  f.until = "2026-03-02";
  f.min_light_sources = 6;
  f.limit = 100;
  qs.push_back({"one day, >= 6 light sources, limit 100", f});
  f = {};
  f.degradation = "oil";
  f.since = "2026-12-01";
  f.until = "2027-01-01";
  f.min_light_sources = 6;
  qs.push_back({"accepted oil, >= 6 light sources, this month (no limit)", f});
  f = {};
  f.degradation = "dust";
  f.limit = 1000;
  f.sort = "shift";
  qs.push_back({"dust, sorted by shift, limit 1000", f});
  std::printf(
      "| filtered pair query | rows | SQLite p50 ms | SQLite p95 ms | PostgreSQL shared p50 ms | PostgreSQL shared p95 "
      "ms |"
      " PostgreSQL rig p50 ms | PostgreSQL rig p95 ms |\n|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (auto& q : qs) {
    auto lite = time_query([&] {
      auto r = query_pairs(local, q.f);
      return r ? r->rows.size() : 0;
    });
    auto pg = time_query([&] {
      auto r = shared::query_shared_pairs(*shared, q.f);
      return r ? r->rows.size() : 0;
    });
    Percentiles rig;
    if (direct)
      rig = time_query([&] {
        auto r = query_pairs(*direct, q.f);
        return r ? r->rows.size() : 0;
      });
    const bool same = lite.rows == pg.rows && (!direct || lite.rows == rig.rows);
    std::printf("| %s | %zu%s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", q.name, lite.rows,
                same ? "" : " (PostgreSQL: different!)", lite.p50, lite.p95, pg.p50, pg.p95, rig.p50, rig.p95);
    std::fflush(stdout);
  }
  fs::remove_all(dir);
}

}  // namespace flarerig::bench
