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
  auto s = shared.in_transaction("counting the shared catalogue", [&](SharedTransaction& tx) -> Status {
    std::map<std::string, size_t> index;
    auto rigs = tx.exec(kRigs, {rig});  // an unset rig binds NULL: every rig
    if (!rigs) return std::unexpected(rigs.error());
    for (size_t i = 0; i < rigs->rows.size(); ++i) {
      RigStats r;
      r.rig_uid = rigs->text(i, 0);
      r.host = rigs->text(i, 1);
      r.root = rigs->text(i, 2);
      r.last_synced_at = rigs->text(i, 3);
      r.stats.sessions = rigs->integer(i, 4);
      r.stats.scenes = rigs->integer(i, 5);
      r.stats.degradations = rigs->integer(i, 6);
      r.stats.pairs_accepted = rigs->integer(i, 7);
      r.stats.pairs_rejected = rigs->integer(i, 8);
      r.stats.bytes = rigs->integer(i, 9);
      for (const char* kind : {"gt", "flare", "dark", "psf"})
        r.stats.captures_by_kind[kind] = 0;  // as Catalog::stats() lists them
      index[r.rig_uid] = out.rigs.size();
      out.rigs.push_back(std::move(r));
    }
    auto kinds = tx.exec(kCapturesByKind);
    if (!kinds) return std::unexpected(kinds.error());
    for (size_t i = 0; i < kinds->rows.size(); ++i)
      if (auto it = index.find(kinds->text(i, 0)); it != index.end())
        out.rigs[it->second].stats.captures_by_kind[kinds->text(i, 1)] = kinds->integer(i, 2);
    auto pairs = tx.exec(kPairsByDegradation);
    if (!pairs) return std::unexpected(pairs.error());
    for (size_t i = 0; i < pairs->rows.size(); ++i)
      if (auto it = index.find(pairs->text(i, 0)); it != index.end())
        out.rigs[it->second].stats.pairs_by_degradation[pairs->text(i, 1)] = pairs->integer(i, 2);
    if (rig && out.rigs.empty()) {
      auto roots = tx.exec("SELECT host || ':' || root FROM rig_root ORDER BY root");
      if (!roots) return std::unexpected(roots.error());
      for (size_t i = 0; i < roots->rows.size(); ++i) known.push_back(roots->text(i, 0));
    }
    return {};
  });
  if (!s) return std::unexpected(s.error());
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
