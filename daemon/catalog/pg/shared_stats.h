// `catalog stats` on the shared catalogue: what each rig has pushed (`catalog sync`) and the lab's total,
// counted as Catalog::stats() counts one dataset root, so a rig's row equals its own `catalog stats`.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "daemon/catalog/catalog.h"
#include "daemon/catalog/pg/shared_catalog.h"

namespace flarerig::shared {

struct RigStats {
  std::string rig_uid, host, root, last_synced_at;
  CatalogStats stats;
};

struct SharedStats {
  std::vector<RigStats> rigs;  // by root, then uid
  CatalogStats total;          // the sum over `rigs`
};

// rig: a rig uid, host name or dataset root as recorded by `catalog sync`; unset: every rig. NotFound
// (naming the rigs there are) when a rig is asked for and none matches.
Result<SharedStats> shared_stats(SharedCatalog& shared, const std::optional<std::string>& rig = std::nullopt);

}  // namespace flarerig::shared
