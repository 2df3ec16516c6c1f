// Constant SQL with every filter a bound parameter ("$n IS NULL OR ..."): PostgreSQL plans an unnamed
// statement with the values it is given, so the unset filters fold away. ORDER BY comes from a fixed map.
#include "daemon/catalog/pg/shared_queries.h"

#include "daemon/catalog/query_terms.h"

#include <cstdlib>

#include <fmt/format.h>

namespace flarerig::shared {
namespace {

// The filters on pair_rows_sql(PairScope::AcrossRigs).
constexpr const char* kSharedPairFilters = R"SQL(
SELECT * FROM p
WHERE ($1::text IS NULL OR degradation = $1::text)
  AND ($2::bigint IS NULL OR session_id = $2::bigint)
  AND ($3::bigint IS NULL OR scene_id = $3::bigint)
  AND ($4::text IS NULL OR operator = $4::text)
  AND ($5::text IS NULL OR camera_model = $5::text OR camera_serial = $5::text)
  AND ($6::text IS NULL OR captured_at >= $6::text)
  AND ($7::text IS NULL OR captured_at < $7::text)
  AND ($8::text IS NULL OR verdict = $8::text)
  AND ($9::float8 IS NULL OR shift_px >= $9::float8)
  AND ($10::float8 IS NULL OR shift_px <= $10::float8)
  AND ($11::float8 IS NULL OR confidence >= $11::float8)
  AND ($12::bigint IS NULL OR light_sources >= $12::bigint)
  AND ($13::bigint IS NULL OR light_sources <= $13::bigint)
  AND ($14::text IS NULL OR rig_uid = $14::text OR rig_host = $14::text OR rig_root = $14::text)
)SQL";

}  // namespace

Table to_table(const pg::NativeResult& r) {
  Table t;
  t.columns = r.columns;
  for (const auto& row : r.rows) {
    std::vector<SqlValue> out;
    for (size_t c = 0; c < row.size(); ++c) {
      const unsigned type = r.types[c];
      if (!row[c])
        out.emplace_back(nullptr);
      else if (type == 20 || type == 21 || type == 23)
        out.emplace_back(static_cast<std::int64_t>(std::strtoll(row[c]->c_str(), nullptr, 10)));  // int8, int2, int4
      else if (type == 700 || type == 701 || type == 1700)
        out.emplace_back(std::strtod(row[c]->c_str(), nullptr));  // float4, float8, numeric
      else
        out.emplace_back(*row[c]);
    }
    t.rows.push_back(std::move(out));
  }
  return t;
}

Result<Table> query_shared_pairs(SharedCatalog& shared, const PairFilter& f, const std::optional<std::string>& rig) {
  auto sort = pair_sort_column(f);
  if (!sort) return std::unexpected(sort.error());
  const std::vector<std::optional<std::string>> values = {
      f.degradation,
      pg::param(f.session),
      pg::param(f.scene),
      f.operator_name,
      f.camera,
      f.since,
      f.until,
      f.verdict == "all" ? std::nullopt : std::optional<std::string>(f.verdict),
      pg::param(f.min_shift_px),
      pg::param(f.max_shift_px),
      pg::param(f.min_confidence),
      pg::param(f.min_light_sources),
      pg::param(f.max_light_sources),
      rig};
  const std::string sql = pair_rows_sql(PairScope::AcrossRigs) + kSharedPairFilters + " ORDER BY " + *sort +
                          (f.descending ? " DESC" : " ASC") + ", pair_id, rig_uid" +
                          (f.limit > 0 ? " LIMIT " + std::to_string(f.limit) : "");
  Table out;
  auto s = shared.in_transaction("querying pairs", [&](SharedTransaction& tx) -> Status {
    // The joins in the order written (pair first, then its captures, scene, session, degradation): a walk
    // along a pair index that stops at the LIMIT. Searching all orders of the 8-way join cost 80-200 ms of
    // planning per query, more than running it (EXPLAIN ANALYZE, 30k pairs; bench/RESULTS.md #18).
    if (auto r = tx.exec("SET LOCAL join_collapse_limit = 1"); !r) return std::unexpected(r.error());
    auto r = tx.exec(sql, values);
    if (!r) return std::unexpected(r.error());
    out = to_table(*r);
    return {};
  });
  if (!s) return std::unexpected(s.error());
  return out;
}

}  // namespace flarerig::shared
