// Ghost analyses in the catalogue: one per capture (the latest replaces the previous in one
// transaction), its ghosts and unexplained candidates; read back as JSON for `catalog` users.
#pragma once
#include <optional>

#include <nlohmann/json.hpp>

#include "daemon/analysis/ghost_analysis.h"
#include "daemon/catalog/catalog.h"

namespace flarerig {

// `pair_id`: the pair whose flare layer was analysed (mode "pair"), else none.
Status store_ghost_analysis(Catalog& catalog, RowId capture_id, std::optional<RowId> pair_id,
                            const GhostAnalysis& analysis);
// The same rows inside the caller's transaction (a multi-view take: capture row, analysis, cursor commit together).
Status write_ghost_analysis(Catalog& catalog, RowId capture_id, std::optional<RowId> pair_id,
                            const GhostAnalysis& analysis);
// The stored analysis of a capture with its ghosts; NotFound when it was never analysed.
Result<nlohmann::json> load_ghost_analysis(Catalog& catalog, RowId capture_id);

}  // namespace flarerig
