#include "daemon/catalog/synth_queries.h"

namespace flarerig {

Result<std::vector<PairLightSource>> accepted_pair_light_sources(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT pr.id, d.kind, g.path, g.sha256, f.path, f.sha256, ls.idx, ls.x_px, ls.y_px, ls.area_px, ls.peak, "
      "ls.saturated, pr.dx_px, pr.dy_px, pr.rotation_deg "
      "FROM pair pr JOIN capture g ON g.id = pr.gt_capture_id JOIN capture f ON f.id = pr.flare_capture_id "
      "JOIN degradation d ON d.id = f.degradation_id JOIN light_source ls ON ls.capture_id = g.id "
      "WHERE pr.verdict = 'accepted' AND g.status = 'ok' AND f.status = 'ok' ORDER BY pr.id, ls.idx");
  if (!st) return std::unexpected(st.error());
  std::vector<PairLightSource> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    PairLightSource p;
    p.pair_id = st->column_int(0);
    p.degradation = st->column_text(1);
    p.gt_path = st->column_text(2);
    p.gt_sha256 = st->column_text(3);
    p.flare_path = st->column_text(4);
    p.flare_sha256 = st->column_text(5);
    p.source_idx = static_cast<int>(st->column_int(6));
    p.x_px = st->column_double(7);
    p.y_px = st->column_double(8);
    p.area_px = st->column_double(9);
    p.peak = st->column_double(10);
    p.saturated = st->column_int(11) != 0;
    p.dx_px = st->column_double(12);
    p.dy_px = st->column_double(13);
    p.rotation_deg = st->column_double(14);
    out.push_back(std::move(p));
  }
  return out;
}

Result<std::vector<PairGroundTruth>> accepted_pair_ground_truths(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT g.id, g.path, g.sha256, count(*) FROM pair pr JOIN capture g ON g.id = pr.gt_capture_id "
      "WHERE pr.verdict = 'accepted' AND g.status = 'ok' GROUP BY g.id ORDER BY g.id");
  if (!st) return std::unexpected(st.error());
  std::vector<PairGroundTruth> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    PairGroundTruth g;
    g.capture_id = st->column_int(0);
    g.path = st->column_text(1);
    g.sha256 = st->column_text(2);
    g.pairs = static_cast<int>(st->column_int(3));
    out.push_back(std::move(g));
  }
  return out;
}

Result<std::vector<CatalogGhost>> accepted_pair_ghosts(Catalog& catalog) {
  auto st = catalog.db().prepare(
      "SELECT ga.capture_id, ga.mode, c.path, c.sha256, COALESCE(ga.pair_id, 0), COALESCE(pg.path, ''), "
      "COALESCE(pg.sha256, ''), "
      "ga.centre_x_px, ga.centre_y_px, gh.source_idx, gh.source_x_px, gh.source_y_px, "
      "gh.idx, gh.x_px, gh.y_px, gh.radius_px, gh.k, COALESCE(gh.line_distance_px, 0) "
      "FROM ghost_analysis ga JOIN capture c ON c.id = ga.capture_id JOIN ghost gh ON gh.capture_id = ga.capture_id "
      "LEFT JOIN pair pp ON pp.id = ga.pair_id LEFT JOIN capture pg ON pg.id = pp.gt_capture_id "
      "WHERE ga.centre_constraint != 'none' AND gh.source_idx IS NOT NULL AND c.status = 'ok' "
      "AND ((ga.mode = 'pair' AND pp.verdict = 'accepted' AND pg.status = 'ok') "
      "  OR (ga.mode = 'image' AND EXISTS (SELECT 1 FROM pair pr WHERE pr.verdict = 'accepted' "
      "                                    AND (pr.gt_capture_id = c.id OR pr.flare_capture_id = c.id)))) "
      "ORDER BY ga.capture_id, gh.source_idx, gh.idx");
  if (!st) return std::unexpected(st.error());
  std::vector<CatalogGhost> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    CatalogGhost g;
    g.capture_id = st->column_int(0);
    g.mode = st->column_text(1);
    g.path = st->column_text(2);
    g.sha256 = st->column_text(3);
    g.pair_id = st->column_int(4);
    g.gt_path = st->column_text(5);
    g.gt_sha256 = st->column_text(6);
    g.centre_x = st->column_double(7);
    g.centre_y = st->column_double(8);
    g.source_idx = static_cast<int>(st->column_int(9));
    g.source_x = st->column_double(10);
    g.source_y = st->column_double(11);
    g.ghost_idx = static_cast<int>(st->column_int(12));
    g.x_px = st->column_double(13);
    g.y_px = st->column_double(14);
    g.radius_px = st->column_double(15);
    g.k = st->column_double(16);
    g.line_distance_px = st->column_double(17);
    out.push_back(std::move(g));
  }
  return out;
}

Result<nlohmann::json> calibration_summary(Catalog& catalog, RowId run_id) {
  auto st = catalog.db().prepare("SELECT summary_json FROM calibration_run WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, run_id);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row)
    return fail(ErrorCode::NotFound, "no calibration run " + std::to_string(run_id) + " in " + catalog.root().string() +
                                         " (see `flarerig catalog calibrations`)");
  if (st->column_is_null(0))
    return fail(ErrorCode::NotFound, "calibration run " + std::to_string(run_id) + " has no analysis yet (no summary)");
  auto summary = nlohmann::json::parse(st->column_text(0), nullptr, false);
  if (summary.is_discarded())
    return fail(ErrorCode::BadInput, "calibration run " + std::to_string(run_id) + ": its stored summary is not JSON");
  return summary;
}

}  // namespace flarerig
