// What the catalogue's queries on SQLite (queries.cpp) and on the shared catalogue (pg/shared_queries.cpp)
// share: the pair rows (written once), their sort keys and verdicts, and a value as JSON.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/catalog/queries.h"

namespace flarerig {

// The column `filter.sort` orders pairs by (a fixed list); BadInput for an unknown sort key or verdict.
Result<std::string> pair_sort_column(const PairFilter& filter);

// The pair rows, one per pair with everything a filter or a training loader wants, as a CTE `p` (the caller
// adds its SELECT ... FROM p and filters): on one rig's catalogue, or across every rig of the shared one
// (each join also on rig_uid; the rig's uid, host and root first).
enum class PairScope { OneRig, AcrossRigs };
std::string pair_rows_sql(PairScope scope);

nlohmann::json sql_value_to_json(const SqlValue& v);

}  // namespace flarerig
