// Pair queries on the shared catalogue: the filters of `catalog pairs` on SQLite (PairFilter) plus the
// rig, over every rig's pairs; rows carry the rig (uid, host, root) so each file resolves to root/path.
#pragma once
#include <optional>
#include <string>

#include "daemon/catalog/pg/shared_catalog.h"
#include "daemon/catalog/queries.h"

namespace flarerig::shared {

// rig: a rig uid, host name or dataset root path as recorded by `catalog sync`; unset: every rig.
Result<Table> query_shared_pairs(SharedCatalog& shared, const PairFilter& filter,
                                 const std::optional<std::string>& rig = std::nullopt);

// Turns a PostgreSQL result into the Table the SQLite queries return (integers, reals, text, nulls).
Table to_table(const pg::NativeResult& r);

}  // namespace flarerig::shared
