#include "bench/bench_must.h"
#include "bench/catalog_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <fmt/format.h>
#include <sqlite3.h>

#include "daemon/catalog/queries.h"
#include "daemon/catalog/verify.h"
#include "drivers/core/sha256.h"

namespace flarerig::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

const char* kKinds[] = {"oil", "dust", "fingerprint", "scratch", "other"};

// 100 flare shots per scene (4 degradations x 25), one GT with 0-12 light sources; shifts mostly tiny,
// a few bumps; verdict from the thresholds.
double generate(Catalog& cat, int flare_rows, std::mt19937_64& rng) {
  std::exponential_distribution<double> shift(1 / 0.04);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> sources(0, 12), kind(0, 4);
  const auto t0 = Clock::now();
  auto session = cat.create_session("bench", "", "{}", std::nullopt, std::nullopt);
  int scene_idx = 0, written = 0;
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
      std::vector<LightSourceRow> ls(static_cast<size_t>(sources(rng)));
      must(cat.insert_light_sources(*gt_id, ls), "insert light sources");
      for (int d = 0; d < 4; ++d) {
        auto deg = cat.add_degradation(*scene, d, kKinds[kind(rng)], "");
        for (int k = 0; k < 25 && written < flare_rows; ++k, ++written) {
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
          must(cat.insert_pair({*gt_id, *id, dx, dy, 0.0, conf, false, true, ok ? "accepted" : "rejected",
                                ok ? "" : "camera moved", "2026-01-01T00:00:00Z"}),
               "insert a pair");
        }
      }
    }
    must(tx->commit(), "commit the rows");
  }
  return ms_since(t0);
}

// The same rows (capture + pair per flare shot) on the same schema through two prepared statements in
// plain sqlite3: the floor for our API.
double bare_insert(const fs::path& root, int rows) {
  RowId scene = 0, deg = 0, gt = 0;
  {
    auto cat = Catalog::open(root);  // the real schema, migrations and all
    auto s = cat->create_session("bare", "", "{}", std::nullopt, std::nullopt);
    scene = *cat->add_scene(*s, 0, "");
    deg = *cat->add_degradation(scene, 0, "oil", "");
    CaptureRow g;
    g.scene_id = scene;
    g.kind = "gt";
    g.path = "gt.png";
    g.sha256 = std::string(64, 'a');
    g.bytes = g.width = g.height = 1;
    g.captured_at = "2026-01-01T00:00:00Z";
    gt = *cat->insert_capture(g);
  }
  sqlite3* db = nullptr;
  sqlite3_open((root / Catalog::kFileName).c_str(), &db);
  sqlite3_exec(db, "PRAGMA foreign_keys = ON", nullptr, nullptr, nullptr);
  sqlite3_stmt *cap = nullptr, *pair = nullptr;
  sqlite3_prepare_v2(
      db,
      "INSERT INTO capture(scene_id, degradation_id, kind, seq, path, sha256, bytes, width, height, iso, shutter_s,"
      " aperture_f, focal_length_mm, white_balance, camera_serial, captured_at, status, take)"
      " VALUES (?1,?2,'flare',?3,?4,?5,1,6000,4000,400,0.25,8,35,'daylight','S','2026-01-01T00:00:00Z','ok',1)",
      -1, &cap, nullptr);
  sqlite3_prepare_v2(
      db,
      "INSERT INTO pair(gt_capture_id, flare_capture_id, dx_px, dy_px, rotation_deg, confidence, scene_change, "
      "settings_match,"
      " verdict, reason, checked_at) VALUES (?1, ?2, 0.01, 0.02, 0, 0.9, 0, 1, 'accepted', '', '2026-01-01T00:00:00Z')",
      -1, &pair, nullptr);
  const std::string sha(64, 'a');
  const auto t0 = Clock::now();
  for (int i = 0; i < rows; ++i) {
    if (i % 10000 == 0) sqlite3_exec(db, i ? "COMMIT; BEGIN" : "BEGIN", nullptr, nullptr, nullptr);
    const std::string path = fmt::format("sessions/s0001/scene-{:05d}/flare-{:06d}.png", i / 100, i);
    sqlite3_bind_int64(cap, 1, scene);
    sqlite3_bind_int64(cap, 2, deg);
    sqlite3_bind_int(cap, 3, i % 25);
    sqlite3_bind_text(cap, 4, path.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(cap, 5, sha.c_str(), -1, SQLITE_STATIC);
    sqlite3_step(cap);
    sqlite3_reset(cap);
    sqlite3_bind_int64(pair, 1, gt);
    sqlite3_bind_int64(pair, 2, sqlite3_last_insert_rowid(db));
    sqlite3_step(pair);
    sqlite3_reset(pair);
  }
  sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
  const double ms = ms_since(t0);
  sqlite3_finalize(cap);
  sqlite3_finalize(pair);
  sqlite3_close(db);
  return ms;
}

}  // namespace

void catalog_bench(int flare_rows) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("flarerig-catbench-{}", ::getpid());
  fs::remove_all(dir);
  std::mt19937_64 rng(42);
  std::printf("\n### Catalogue at scale: %d flare captures (+ GTs, pairs, light sources)\n\n", flare_rows);
  double gen_ms = 0;
  {
    auto cat = Catalog::open(dir / "big");
    gen_ms = generate(*cat, flare_rows, rng);
  }
  const double bare_ms = bare_insert(dir / "bare", flare_rows);
  std::printf("| insert path | flare captures/s | vs bare sqlite3 |\n|---|---:|---:|\n");
  std::printf(
      "| flarerig Catalog API (scene, degradation, GT + light sources, capture + pair rows), 10k-row transactions | "
      "%.0f | %.2fx slower |\n",
      flare_rows / (gen_ms / 1000), gen_ms / bare_ms);
  std::printf("| bare sqlite3 loop on the same schema, capture + pair rows, 10k-row transactions | %.0f | 1 |\n\n",
              flare_rows / (bare_ms / 1000));

  auto cat = *Catalog::open_read_only(dir / "big");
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
  f.degradation = "dust";
  f.limit = 1000;
  f.sort = "shift";
  qs.push_back({"dust, sorted by shift, limit 1000", f});
  std::printf("| filtered pair query | rows | p50 ms | p95 ms |\n|---|---:|---:|---:|\n");
  for (auto& q : qs) {
    std::vector<double> t;
    size_t rows = 0;
    for (int i = 0; i < 20; ++i) {
      const auto t0 = Clock::now();
      auto r = query_pairs(cat, q.f);
      t.push_back(ms_since(t0));
      rows = r ? r->rows.size() : 0;
    }
    std::sort(t.begin(), t.end());
    std::printf("| %s | %zu | %.2f | %.2f |\n", q.name, rows, t[10], t[18]);
    std::fflush(stdout);
  }

  // Verify throughput against raw SHA-256 on the same files.
  const fs::path ds = dir / "files";
  {
    auto c = Catalog::open(ds);
    std::vector<char> buf(4 << 20);
    for (auto& b : buf) b = static_cast<char>(rng());
    auto tx = Transaction::begin(c->db());
    for (int i = 0; i < 64; ++i) {
      const std::string rel = fmt::format("sessions/s0001/scene-01/f{:03d}.png", i);
      fs::create_directories((ds / rel).parent_path());
      std::ofstream(ds / rel, std::ios::binary).write(buf.data(), static_cast<std::streamsize>(buf.size()));
      CaptureRow r;
      r.kind = "gt";
      r.path = rel;
      r.sha256 = *sha256_file(ds / rel);
      r.bytes = static_cast<std::int64_t>(buf.size());
      r.width = r.height = 1;
      r.captured_at = "2026-01-01T00:00:00Z";
      must(c->insert_capture(r), "insert a capture");
    }
    must(tx->commit(), "commit the captures");
  }
  auto c = *Catalog::open_read_only(ds);
  const auto t0 = Clock::now();
  for (int i = 0; i < 64; ++i)
    must(sha256_file(ds / fmt::format("sessions/s0001/scene-01/f{:03d}.png", i)), "hash a file");
  const double raw_ms = ms_since(t0);
  auto v = verify_dataset(c, std::max(1u, std::thread::hardware_concurrency()));
  std::printf("\n| verify of 64 x 4 MiB files (page cache warm) | MB/s |\n|---|---:|\n");
  std::printf("| raw SHA-256, one thread | %.0f |\n", 64 * 4.194304 / (raw_ms / 1000));
  std::printf("| flarerig catalog verify, %u threads | %.0f |\n", std::max(1u, std::thread::hardware_concurrency()),
              static_cast<double>(v->bytes_hashed) / 1e6 / v->seconds);
  fs::remove_all(dir);
}

}  // namespace flarerig::bench
