#include "daemon/engine/reconcile.h"

#include <set>
#include <system_error>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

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
  // Captures live under sessions/ and calibrations/cNNNN/frames/ (a run's reports sit beside frames/).
  auto scan = [&](const fs::path& dir, bool frames_only) -> Status {
    if (std::error_code none; !fs::is_directory(dir, none)) return {};
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      if (frames_only && it->path().parent_path().filename() != "frames") continue;
      const std::string rel = fs::relative(it->path(), root, ec).generic_string();
      if (!known.contains(rel)) orphans.push_back(rel);
    }
    if (ec) return fail(ErrorCode::Io, "cannot scan " + dir.string() + ": " + ec.message());
    return {};
  };
  if (auto s = scan(root / "sessions", false); !s) return std::unexpected(s.error());
  if (auto s = scan(root / "calibrations", true); !s) return std::unexpected(s.error());

  if (!orphans.empty()) {
    report.quarantine_dir = fmt::format("quarantine/{:%Y%m%dT%H%M%S}", fmt::gmtime(std::time(nullptr)));
    for (const auto& rel : orphans) {
      const fs::path to = root / report.quarantine_dir / rel;
      fs::create_directories(to.parent_path(), ec);
      if (ec) return fail(ErrorCode::Io, "cannot create " + to.parent_path().string() + ": " + ec.message());
      fs::rename(root / rel, to, ec);
      if (ec) return fail(ErrorCode::Io, "cannot quarantine " + rel + ": " + ec.message());
      report.quarantined.push_back(rel);
      (void)catalog.append_event(std::nullopt, "quarantined",
                                 nlohmann::json{{"path", rel}, {"to", (fs::path(report.quarantine_dir) / rel).generic_string()},
                                                {"why", "file without a catalogue row (crash before commit)"}}.dump());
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
