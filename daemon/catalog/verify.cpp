#include "daemon/catalog/verify.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include "daemon/catalog/dataset_files.h"
#include "daemon/catalog/progress.h"
#include "drivers/core/sha256.h"

namespace flarerig {

nlohmann::json VerifyReport::to_json() const {
  return {{"ok", ok()},
          {"files_checked", files_checked},
          {"bytes_hashed", bytes_hashed},
          {"seconds", seconds},
          {"missing", missing},
          {"altered", altered},
          {"orphans", orphans},
          {"database", database}};
}

Result<VerifyReport> verify_dataset(Catalog& catalog, unsigned threads,
                                    const std::function<void(std::int64_t, std::int64_t, std::int64_t)>& progress) {
  namespace fs = std::filesystem;
  const auto t0 = std::chrono::steady_clock::now();
  VerifyReport report;
  // The database itself first: the engine's own checks (Database::integrity_problems).
  auto problems = catalog.db().integrity_problems();
  if (!problems) return std::unexpected(problems.error());
  report.database = std::move(*problems);
  struct Item {
    std::string path, sha;
  };
  std::vector<Item> items;
  {
    // The captures, then the reflective pairs' files (content-addressed the same way).
    auto st = catalog.db().prepare(
        "SELECT path, sha256 FROM (SELECT 0 AS t, id, path, sha256 FROM capture WHERE status <> 'missing' "
        "UNION ALL SELECT 1, id, fused_path, fused_sha256 FROM reflective_pair UNION ALL SELECT 2, id, support_path, "
        "support_sha256 FROM reflective_pair "
        "UNION ALL SELECT 3, id, report_path, report_sha256 FROM reflective_pair) AS files ORDER BY t > 0, id, t");
    if (!st) return std::unexpected(st.error());
    for (;;) {
      auto row = st->step();
      if (!row) return std::unexpected(row.error());
      if (!*row) break;
      items.push_back({st->column_text(0), st->column_text(1)});
    }
  }
  std::set<std::string> known;
  for (const auto& i : items) known.insert(i.path);
  auto on_disk = capture_files_on_disk(catalog.root());  // the same folders reconcile scans
  if (!on_disk) return std::unexpected(on_disk.error());
  auto fused = fused_files_on_disk(catalog.root());
  if (!fused) return std::unexpected(fused.error());
  on_disk->insert(on_disk->end(), fused->begin(), fused->end());
  for (const auto& rel : *on_disk)
    if (!known.contains(rel)) report.orphans.push_back(rel);

  std::atomic<size_t> next{0};
  std::atomic<std::int64_t> done{0}, bytes{0};
  std::mutex m;
  auto worker = [&] {
    for (size_t i; (i = next.fetch_add(1)) < items.size();) {
      const fs::path p = catalog.root() / items[i].path;
      std::error_code e;
      if (!fs::exists(p, e)) {
        std::lock_guard lock(m);
        report.missing.push_back(items[i].path);
      } else if (auto h = sha256_file(p); !h || *h != items[i].sha) {
        std::lock_guard lock(m);
        report.altered.push_back(items[i].path);
      }
      bytes += static_cast<std::int64_t>(fs::file_size(p, e));
      ++done;
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < std::max(1u, threads); ++t) pool.emplace_back(worker);
  while (done < static_cast<std::int64_t>(items.size())) {
    if (progress) progress(done, static_cast<std::int64_t>(items.size()), bytes);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (auto& t : pool) t.join();
  if (progress) progress(done, static_cast<std::int64_t>(items.size()), bytes);
  std::sort(report.missing.begin(), report.missing.end());
  std::sort(report.altered.begin(), report.altered.end());
  report.files_checked = done;
  report.bytes_hashed = bytes;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace flarerig
