#include "daemon/engine/reconcile.h"

#include <set>
#include <system_error>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "daemon/catalog/dataset_files.h"
#include "daemon/catalog/progress.h"

namespace flarerig {

Result<ReconcileReport> reconcile_dataset(Catalog& catalog) {
  namespace fs = std::filesystem;
  ReconcileReport report;
  auto rows = all_capture_files(catalog);
  if (!rows) return std::unexpected(rows.error());
  std::set<std::string> known;
  for (const auto& r : *rows) known.insert(r.path);

  const fs::path root = catalog.root();
  std::error_code ec;
  std::vector<std::string> orphans;
  auto on_disk = capture_files_on_disk(root);
  if (!on_disk) return std::unexpected(on_disk.error());
  for (const auto& rel : *on_disk)
    if (!known.contains(rel)) orphans.push_back(rel);

  if (!orphans.empty()) {
    // A folder per reconcile, never shared: two in the same second must not replace each other's files.
    const std::string stamp = fmt::format("quarantine/{:%Y%m%dT%H%M%S}", fmt::gmtime(std::time(nullptr)));
    report.quarantine_dir = stamp;
    for (int n = 2; fs::exists(root / report.quarantine_dir, ec); ++n)
      report.quarantine_dir = fmt::format("{}-{}", stamp, n);
    for (const auto& rel : orphans) {
      const fs::path to = root / report.quarantine_dir / rel;
      fs::create_directories(to.parent_path(), ec);
      if (ec) return fail(ErrorCode::Io, "cannot create " + to.parent_path().string() + ": " + ec.message());
      fs::rename(root / rel, to, ec);
      if (ec) return fail(ErrorCode::Io, "cannot quarantine " + rel + ": " + ec.message());
      report.quarantined.push_back(rel);
      (void)catalog.append_event(std::nullopt, "quarantined",
                                 nlohmann::json{{"path", rel},
                                                {"to", (fs::path(report.quarantine_dir) / rel).generic_string()},
                                                {"why", "file without a catalogue row (crash before commit)"}}
                                     .dump());
    }
  }
  for (const auto& r : *rows) {
    if (r.status == "missing" || fs::exists(root / r.path, ec)) continue;
    if (auto s = mark_capture_missing(catalog, r.id); !s) return std::unexpected(s.error());
    report.missing.push_back(r.path);
    (void)catalog.append_event(std::nullopt, "missing", nlohmann::json{{"capture_id", r.id}, {"path", r.path}}.dump());
  }
  return report;
}

}  // namespace flarerig
