// `flarerig export --catalog postgresql://...`: a training set from the lab's shared catalogue — the pairs
// of every rig (or --rig's) that match the filters, their files taken from each rig's dataset root as
// `catalog sync` recorded it (a shared mount, or this machine) or from the store `catalog sync --files DEST`
// filled (DEST/<rig uid>/<path>). Every source file's SHA-256 is checked against the catalogue before it
// is used: a root that changed since its sync must not slip a different image into a training set.
#pragma once
#include <filesystem>
#include <optional>
#include <string>

#include "daemon/catalog/pg/shared_catalog.h"
#include "daemon/dataset/export.h"

namespace flarerig::shared {

struct SharedExportOptions {
  ExportOptions export_options;
  std::optional<std::string> rig;  // a rig uid, host or root; unset: every rig
  std::filesystem::path files;     // the --files DEST of `catalog sync`; empty: each rig's recorded root
};

// Names are the single-root export's, prefixed by the rig (r<first 8 hex of its uid>_...), so two rigs'
// session 1 never collide. Errors: those of export_pair_rows; NotFound for a missing source file,
// BadInput for one whose hash is not the catalogue's (both name the pair, rig and path).
Result<ExportReport> export_shared_pairs(SharedCatalog& shared, const SharedExportOptions& options);

}  // namespace flarerig::shared
