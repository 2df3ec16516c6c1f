// One transaction per analysis: delete the capture's previous rows, insert the analysis and its ghosts.
#include "daemon/catalog/ghost_store.h"

#include <vector>

namespace flarerig {

Status store_ghost_analysis(Catalog& catalog, RowId capture_id, std::optional<RowId> pair_id, const GhostAnalysis& a) {
  auto tx = Transaction::begin(catalog.db());
  if (!tx) return std::unexpected(tx.error());
  if (auto s = write_ghost_analysis(catalog, capture_id, pair_id, a); !s) return s;
  return tx->commit();
}

Status write_ghost_analysis(Catalog& catalog, RowId capture_id, std::optional<RowId> pair_id, const GhostAnalysis& a) {
  for (const char* sql :
       {"DELETE FROM ghost WHERE capture_id = ?1", "DELETE FROM ghost_analysis WHERE capture_id = ?1"}) {
    auto st = catalog.db().prepare(sql);
    if (!st) return std::unexpected(st.error());
    st->bind(1, capture_id);
    if (auto s = st->run(); !s) return s;
  }
  const bool centred = a.fit.constraint != CentreConstraint::None;
  auto st = catalog.db().prepare(
      "INSERT INTO ghost_analysis(capture_id, mode, pair_id, centre_constraint, centre_x_px, centre_y_px, "
      "centrosymmetry, rms_line_distance_px, "
      "light_sources, candidates, ghosts, note, analysed_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, "
      "?12, ?13)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id).bind(2, a.mode).bind(3, pair_id).bind(4, to_string(a.fit.constraint));
  st->bind(5, centred ? std::optional<double>(a.fit.centre.x) : std::nullopt)
      .bind(6, centred ? std::optional<double>(a.fit.centre.y) : std::nullopt);
  st->bind(7, a.fit.centrosymmetry).bind(8, a.fit.rms_line_distance_px).bind(9, static_cast<int>(a.sources.size()));
  st->bind(10, static_cast<int>(a.candidates.size()))
      .bind(11, static_cast<int>(a.fit.ghosts.size()))
      .bind(12, a.fit.note)
      .bind(13, utc_now_iso8601());
  if (auto s = st->run(); !s) return s;
  std::vector<int> owner(a.candidates.size(), -1);
  for (size_t i = 0; i < a.fit.ghosts.size(); ++i)
    owner[static_cast<size_t>(a.fit.ghosts[i].candidate)] = static_cast<int>(i);
  auto gs = catalog.db().prepare(
      "INSERT INTO ghost(capture_id, idx, x_px, y_px, radius_px, energy, source_idx, source_x_px, source_y_px, k, "
      "line_distance_px) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)");
  if (!gs) return std::unexpected(gs.error());
  for (size_t j = 0; j < a.candidates.size(); ++j) {
    const auto& c = a.candidates[j];
    gs->reset();
    gs->bind(1, capture_id)
        .bind(2, static_cast<int>(j))
        .bind(3, c.x_px)
        .bind(4, c.y_px)
        .bind(5, std::max(c.radius_px, 1e-3))
        .bind(6, c.energy);
    if (owner[j] >= 0) {
      const auto& g = a.fit.ghosts[static_cast<size_t>(owner[j])];
      const auto& s = a.sources[static_cast<size_t>(g.source)];
      gs->bind(7, g.source).bind(8, s.x_px).bind(9, s.y_px).bind(10, g.k).bind(11, g.line_distance_px);
    } else {
      gs->bind(7, nullptr).bind(8, nullptr).bind(9, nullptr).bind(10, nullptr).bind(11, nullptr);
    }
    if (auto s = gs->run(); !s) return s;
  }
  return {};
}

Result<nlohmann::json> load_ghost_analysis(Catalog& catalog, RowId capture_id) {
  auto st = catalog.db().prepare(
      "SELECT mode, pair_id, centre_constraint, centre_x_px, centre_y_px, centrosymmetry, rms_line_distance_px, "
      "light_sources, candidates, "
      "ghosts, note, analysed_at FROM ghost_analysis WHERE capture_id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, capture_id);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (!*row)
    return fail(ErrorCode::NotFound,
                "capture " + std::to_string(capture_id) + " has no ghost analysis (run `flarerig ghosts analyze`)");
  nlohmann::json j = {
      {"capture_id", capture_id},
      {"mode", st->column_text(0)},
      {"pair_id", st->column_is_null(1) ? nlohmann::json(nullptr) : nlohmann::json(st->column_int(1))},
      {"centre_constraint", st->column_text(2)},
      {"centre", st->column_is_null(3) ? nlohmann::json(nullptr)
                                       : nlohmann::json{{"x", st->column_double(3)}, {"y", st->column_double(4)}}},
      {"centrosymmetry", st->column_double(5)},
      {"rms_line_distance_px", st->column_double(6)},
      {"light_sources", st->column_int(7)},
      {"candidates", st->column_int(8)},
      {"ghost_count", st->column_int(9)},
      {"note", st->column_text(10)},
      {"analysed_at", st->column_text(11)}};
  auto gs = catalog.db().prepare(
      "SELECT idx, x_px, y_px, radius_px, energy, source_idx, k, line_distance_px FROM ghost WHERE capture_id = ?1 AND "
      "source_idx IS NOT NULL ORDER BY idx");
  if (!gs) return std::unexpected(gs.error());
  gs->bind(1, capture_id);
  nlohmann::json ghosts = nlohmann::json::array();
  for (;;) {
    auto r = gs->step();
    if (!r) return std::unexpected(r.error());
    if (!*r) break;
    ghosts.push_back({{"idx", gs->column_int(0)},
                      {"x", gs->column_double(1)},
                      {"y", gs->column_double(2)},
                      {"radius_px", gs->column_double(3)},
                      {"energy", gs->column_double(4)},
                      {"source", gs->column_int(5)},
                      {"k", gs->column_double(6)},
                      {"line_distance_px", gs->column_double(7)}});
  }
  j["ghosts"] = ghosts;
  return j;
}

}  // namespace flarerig
