// The dataset catalogue: typed inserts and queries over catalog.sqlite. No SQL is built from strings.
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "daemon/catalog/sqlite.h"
#include "drivers/core/frame.h"

namespace flarerig {

using RowId = std::int64_t;

struct CaptureRow {
  std::optional<RowId> scene_id;
  std::optional<RowId> degradation_id;
  std::string kind;  // gt | flare | dark | psf
  int seq = 0;
  std::string path;  // relative to the dataset root
  std::string sha256;
  std::int64_t bytes = 0;
  int width = 0, height = 0;
  ExposureSettings exposure;
  std::string camera_serial;
  std::string captured_at;  // ISO 8601 UTC
  std::string status = "ok";
  int take = 1;  // 2, 3, ... for retakes of the same planned shot
};

struct LightSourceRow {
  double x_px = 0, y_px = 0, area_px = 0, peak = 0;
  bool saturated = false;
};

struct PairRow {
  RowId gt_capture_id = 0;
  RowId flare_capture_id = 0;
  double dx_px = 0, dy_px = 0, rotation_deg = 0, confidence = 0;
  bool scene_change = false;
  bool settings_match = true;
  std::string verdict;  // accepted | rejected
  std::string reason;
  std::string checked_at;
};

struct PairSummary {
  RowId id = 0;
  int scene_idx = 0;
  std::string degradation_kind;
  std::string gt_path, flare_path;
  double dx_px = 0, dy_px = 0, rotation_deg = 0, confidence = 0;
  bool scene_change = false;
  std::string verdict, reason;
};

struct CatalogStats {
  std::int64_t sessions = 0, scenes = 0, degradations = 0, pairs_accepted = 0, pairs_rejected = 0, bytes = 0;
  std::map<std::string, std::int64_t> captures_by_kind;
  std::map<std::string, std::int64_t> pairs_by_degradation;
};

std::string utc_now_iso8601();

class Catalog {
 public:
  static constexpr const char* kFileName = "catalog.sqlite";
  // Opens (creating and migrating if needed) <root>/catalog.sqlite.
  static Result<Catalog> open(const std::filesystem::path& root);
  static Result<Catalog> open_read_only(const std::filesystem::path& root);
  // A catalogue on a database another opener has already made ready (a rig on PostgreSQL:
  // daemon/catalog/catalog_location.h); the files are under root.
  static Catalog adopt(Database db, std::filesystem::path root) { return Catalog(std::move(db), std::move(root)); }

  Database& db() { return db_; }
  const std::filesystem::path& root() const { return root_; }

  Result<RowId> ensure_camera(const std::string& model, const std::string& serial);
  Result<RowId> ensure_lens(const std::string& model, const std::string& serial);
  Result<RowId> create_session(const std::string& operator_name, const std::string& notes, const std::string& plan_json,
                               std::optional<RowId> camera_id, std::optional<RowId> lens_id);
  Status end_session(RowId session_id, const std::string& status, const std::string& reason);
  Result<RowId> add_scene(RowId session_id, int idx, const std::string& description);
  Result<RowId> add_degradation(RowId scene_id, int idx, const std::string& kind, const std::string& description);
  Result<RowId> insert_capture(const CaptureRow& row);
  Status insert_light_sources(RowId capture_id, const std::vector<LightSourceRow>& sources);
  Result<RowId> insert_pair(const PairRow& row);
  Result<RowId> append_event(std::optional<RowId> session_id, const std::string& kind, const std::string& payload_json);

  Result<std::vector<PairSummary>> pairs_of_session(RowId session_id);
  Result<CatalogStats> stats();

 private:
  Catalog(Database db, std::filesystem::path root) : db_(std::move(db)), root_(std::move(root)) {}
  Database db_;
  std::filesystem::path root_;
};

}  // namespace flarerig
