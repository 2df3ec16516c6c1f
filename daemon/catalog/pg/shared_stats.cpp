// One grouped query per count (rigs, captures by kind, pairs by degradation), each over every rig at
// once: a lab with many rigs costs three round trips, not three per rig.
#include "daemon/catalog/pg/shared_stats.h"

#include <map>
#include <vector>

namespace flarerig::shared {
namespace {

// The rigs selected by $1 (NULL: all) with the counts that are one number per rig.
constexpr const char* kRigs = R"SQL(
SELECT rr.rig_uid::text, rr.host, rr.root, to_char(rr.last_synced_at AT TIME ZONE 'UTC', 'YYYY-MM-DD"T"HH24:MI:SS"Z"'),
       (SELECT count(*) FROM session x WHERE x.rig_uid = rr.rig_uid
          AND NOT EXISTS (SELECT 1 FROM calibration_run cr WHERE cr.rig_uid = x.rig_uid AND cr.session_id = x.id)),
       (SELECT count(*) FROM scene x WHERE x.rig_uid = rr.rig_uid),
       (SELECT count(*) FROM degradation x WHERE x.rig_uid = rr.rig_uid),
       (SELECT count(*) FROM pair x WHERE x.rig_uid = rr.rig_uid AND x.verdict = 'accepted'),
       (SELECT count(*) FROM pair x WHERE x.rig_uid = rr.rig_uid AND x.verdict = 'rejected'),
       (SELECT coalesce(sum(bytes), 0) FROM capture x WHERE x.rig_uid = rr.rig_uid)
FROM rig_root rr
WHERE $1::text IS NULL OR rr.rig_uid::text = $1::text OR rr.host = $1::text OR rr.root = $1::text
ORDER BY rr.root, rr.rig_uid
)SQL";

constexpr const char* kCapturesByKind = "SELECT rig_uid::text, kind, count(*) FROM capture GROUP BY rig_uid, kind";

// As Catalog::stats(): every pair (either verdict) by its flare capture's degradation kind.
constexpr const char* kPairsByDegradation = R"SQL(
SELECT p.rig_uid::text, d.kind, count(*)
FROM pair p
JOIN capture f ON f.rig_uid = p.rig_uid AND f.id = p.flare_capture_id
JOIN degradation d ON d.rig_uid = f.rig_uid AND d.id = f.degradation_id
GROUP BY p.rig_uid, d.kind
)SQL";

void add(CatalogStats& into, const CatalogStats& s) {
  into.sessions += s.sessions;
  into.scenes += s.scenes;
  into.degradations += s.degradations;
  into.pairs_accepted += s.pairs_accepted;
  into.pairs_rejected += s.pairs_rejected;
  into.bytes += s.bytes;
  for (const auto& [k, v] : s.captures_by_kind) into.captures_by_kind[k] += v;
  for (const auto& [k, v] : s.pairs_by_degradation) into.pairs_by_degradation[k] += v;
}

}  // namespace

Result<SharedStats> shared_stats(SharedCatalog& shared, const std::optional<std::string>& rig) {
  SharedStats out;
  std::vector<std::string> known;
  try {
    pqxx::read_transaction tx(shared.conn());  // one snapshot: a sync committing meanwhile is all in or all out
    std::map<std::string, size_t> index;
    const std::vector<const char*> param = {rig ? rig->c_str() : nullptr};  // nullptr binds NULL: every rig
    for (const auto& row : tx.exec_params(kRigs, pqxx::prepare::make_dynamic_params(param))) {
      RigStats r;
      r.rig_uid = row[0].as<std::string>();
      r.host = row[1].as<std::string>();
      r.root = row[2].as<std::string>();
      r.last_synced_at = row[3].as<std::string>();
      r.stats.sessions = row[4].as<std::int64_t>();
      r.stats.scenes = row[5].as<std::int64_t>();
      r.stats.degradations = row[6].as<std::int64_t>();
      r.stats.pairs_accepted = row[7].as<std::int64_t>();
      r.stats.pairs_rejected = row[8].as<std::int64_t>();
      r.stats.bytes = row[9].as<std::int64_t>();
      for (const char* kind : {"gt", "flare", "dark", "psf"})
        r.stats.captures_by_kind[kind] = 0;  // as Catalog::stats() lists them
      index[r.rig_uid] = out.rigs.size();
      out.rigs.push_back(std::move(r));
    }
    for (const auto& row : tx.exec(kCapturesByKind))
      if (auto it = index.find(row[0].as<std::string>()); it != index.end())
        out.rigs[it->second].stats.captures_by_kind[row[1].as<std::string>()] = row[2].as<std::int64_t>();
    for (const auto& row : tx.exec(kPairsByDegradation))
      if (auto it = index.find(row[0].as<std::string>()); it != index.end())
        out.rigs[it->second].stats.pairs_by_degradation[row[1].as<std::string>()] = row[2].as<std::int64_t>();
    if (rig && out.rigs.empty())
      for (const auto& row : tx.exec("SELECT host || ':' || root FROM rig_root ORDER BY root"))
        known.push_back(row[0].as<std::string>());
  } catch (const std::exception& e) {
    return std::unexpected(pg_error(e, "counting the shared catalogue"));
  }
  if (rig && out.rigs.empty()) {
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    return fail(ErrorCode::NotFound,
                "no rig '" + *rig + "' in the shared catalogue (a rig is named by its uid, host or dataset root; " +
                    (known.empty() ? std::string("no rig has synced yet") : "its rigs: " + list) + ")");
  }
  for (const auto& r : out.rigs) add(out.total, r.stats);
  return out;
}

}  // namespace flarerig::shared
