// One shot, crash-safely: capture to a temporary name -> fsync -> rename -> fsync dir -> SHA-256; then
// everything the shot adds to the catalogue commits in one transaction.
#pragma once
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "daemon/analysis/light_sources.h"
#include "daemon/catalog/catalog.h"
#include "drivers/camera.h"

namespace flarerig {

struct DurableShot {
  Frame frame;
  std::string relative_path;  // relative to the dataset root
  std::string sha256;
  std::int64_t bytes = 0;
};

// Captures into <root>/<relative_stem><ext>; the file is durable under its final name when this returns.
Result<DurableShot> take_durable_shot(Camera& camera, const std::filesystem::path& root,
                                      const std::string& relative_stem);

std::vector<LightSourceRow> to_rows(const std::vector<LightSource>& sources);

// Inserts the capture row and its light sources inside the caller's transaction; returns the capture id.
Result<RowId> insert_shot_rows(Catalog& catalog, const DurableShot& shot, CaptureRow row,
                               const std::vector<LightSource>& sources);

// Inserts the capture row and its light sources, calls `more` (pairs, step advance, events) inside the
// same transaction, and commits. Returns the capture id.
Result<RowId> commit_shot(Catalog& catalog, const DurableShot& shot, CaptureRow row,
                          const std::vector<LightSource>& sources,
                          const std::function<Status(RowId capture_id)>& more = {});

}  // namespace flarerig
