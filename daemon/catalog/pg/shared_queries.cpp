// Constant SQL with every filter a bound parameter ("$n IS NULL OR ..."): PostgreSQL plans an unnamed
// statement with the values it is given, so the unset filters fold away. ORDER BY comes from a fixed map.
#include "daemon/catalog/pg/shared_queries.h"

#include <map>

#include <fmt/format.h>

namespace flarerig::shared {
namespace {

constexpr const char* kSharedPairs = R"SQL(
WITH p AS (
  SELECT pr.rig_uid::text AS rig_uid, rr.host AS rig_host, rr.root AS rig_root,
         pr.id AS pair_id, s.id AS session_id, s.operator AS operator, sc.id AS scene_id, sc.idx + 1 AS scene,
         d.kind AS degradation, d.idx + 1 AS degradation_index, d.description AS degradation_note,
         cam.model AS camera_model, cam.serial AS camera_serial,
         g.id AS gt_capture_id, g.path AS gt_path, f.id AS flare_capture_id, f.path AS flare_path,
         f.captured_at AS captured_at, f.iso AS iso, f.shutter_s AS shutter_s, f.aperture_f AS aperture_f,
         pr.dx_px AS dx_px, pr.dy_px AS dy_px, pr.rotation_deg AS rotation_deg,
         pr.shift_px AS shift_px, pr.confidence AS confidence,
         pr.scene_change AS scene_change, pr.verdict AS verdict, pr.reason AS reason,
         (SELECT count(*) FROM light_source ls WHERE ls.rig_uid = g.rig_uid AND ls.capture_id = g.id) AS light_sources,
         g.sha256 AS gt_sha256, f.sha256 AS flare_sha256
  FROM pair pr
  JOIN rig_root rr ON rr.rig_uid = pr.rig_uid
  JOIN capture f ON f.rig_uid = pr.rig_uid AND f.id = pr.flare_capture_id
  JOIN capture g ON g.rig_uid = pr.rig_uid AND g.id = pr.gt_capture_id
  JOIN scene sc ON sc.rig_uid = f.rig_uid AND sc.id = f.scene_id
  JOIN session s ON s.rig_uid = sc.rig_uid AND s.id = sc.session_id
  JOIN degradation d ON d.rig_uid = f.rig_uid AND d.id = f.degradation_id
  LEFT JOIN camera cam ON cam.rig_uid = s.rig_uid AND cam.id = s.camera_id
)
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

template <typename T>
std::optional<std::string> param(const std::optional<T>& v) {
  if (!v) return std::nullopt;
  if constexpr (std::is_same_v<T, std::string>)
    return *v;
  else if constexpr (std::is_floating_point_v<T>)
    return fmt::format("{:.17g}", *v);
  else
    return std::to_string(*v);
}

}  // namespace

Table to_table(const pqxx::result& r) {
  Table t;
  const auto n = static_cast<int>(r.columns());
  std::vector<pqxx::oid> types;
  for (int c = 0; c < n; ++c) {
    t.columns.push_back(r.column_name(c));
    types.push_back(r.column_type(c));
  }
  for (const auto& row : r) {
    std::vector<SqlValue> out;
    for (int c = 0; c < n; ++c) {
      const auto& f = row[c];
      if (f.is_null())
        out.emplace_back(nullptr);
      else if (types[c] == 20 || types[c] == 21 || types[c] == 23)
        out.emplace_back(f.as<std::int64_t>());  // int8, int2, int4
      else if (types[c] == 700 || types[c] == 701 || types[c] == 1700)
        out.emplace_back(f.as<double>());  // float4, float8, numeric
      else
        out.emplace_back(f.as<std::string>());
    }
    t.rows.push_back(std::move(out));
  }
  return t;
}

Result<Table> query_shared_pairs(SharedCatalog& shared, const PairFilter& f, const std::optional<std::string>& rig) {
  static const std::map<std::string, std::string> kSort = {{"id", "pair_id"},
                                                           {"shift", "shift_px"},
                                                           {"confidence", "confidence"},
                                                           {"captured_at", "captured_at"},
                                                           {"light_sources", "light_sources"}};
  auto sort = kSort.find(f.sort);
  if (sort == kSort.end())
    return fail(ErrorCode::BadInput,
                "sort by id, shift, confidence, captured_at or light_sources, not '" + f.sort + "'");
  if (f.verdict != "accepted" && f.verdict != "rejected" && f.verdict != "all")
    return fail(ErrorCode::BadInput, "verdict is accepted, rejected or all, not '" + f.verdict + "'");
  const std::vector<std::optional<std::string>> values = {
      f.degradation,
      param(f.session),
      param(f.scene),
      f.operator_name,
      f.camera,
      f.since,
      f.until,
      f.verdict == "all" ? std::nullopt : std::optional<std::string>(f.verdict),
      param(f.min_shift_px),
      param(f.max_shift_px),
      param(f.min_confidence),
      param(f.min_light_sources),
      param(f.max_light_sources),
      rig};
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v ? v->c_str() : nullptr);
  const std::string sql = std::string(kSharedPairs) + " ORDER BY " + sort->second + (f.descending ? " DESC" : " ASC") +
                          ", pair_id, rig_uid" + (f.limit > 0 ? " LIMIT " + std::to_string(f.limit) : "");
  try {
    pqxx::read_transaction tx(shared.conn());
    // The joins in the order written (pair first, then its captures, scene, session, degradation): a walk
    // along a pair index that stops at the LIMIT. Searching all orders of the 8-way join cost 80-200 ms of
    // planning per query, more than running it (EXPLAIN ANALYZE, 30k pairs; bench/RESULTS.md #18).
    tx.exec("SET LOCAL join_collapse_limit = 1");
    return to_table(tx.exec_params(sql, pqxx::prepare::make_dynamic_params(ptrs)));
  } catch (const std::exception& e) {
    return std::unexpected(pg_error(e, "querying pairs"));
  }
}

}  // namespace flarerig::shared
