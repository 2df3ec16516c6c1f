// Session progress (where an operator-guided session stands) and the catalogue queries that crash
// recovery needs: which files the catalogue knows, which rows lost their file.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct SessionProgress {
  RowId session_id = 0;
  std::string state;  // running | awaiting_operator | paused | suspended | done | aborted
  std::string cursor_json;
  std::string plan_json;
};

// Upsert; call inside the transaction of the shot that advances it.
Status save_progress(Catalog& catalog, RowId session_id, const std::string& state, const std::string& cursor_json);
// The newest session that is still open and has progress (there is at most one per dataset root).
Result<std::optional<SessionProgress>> load_open_session(Catalog& catalog);

struct CaptureFile {
  RowId id = 0;
  std::string path;
  std::string status;
};
Result<std::vector<CaptureFile>> all_capture_files(Catalog& catalog);
Status mark_capture_missing(Catalog& catalog, RowId capture_id);
Status set_capture_status(Catalog& catalog, RowId capture_id, const std::string& status);  // ok | rejected | missing

struct StoredCapture {
  std::string path;
  ExposureSettings exposure;
};
Result<StoredCapture> load_capture(Catalog& catalog, RowId capture_id);

}  // namespace flarerig
