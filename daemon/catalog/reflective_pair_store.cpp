// Every refusal is decided before any file is written; the fusion runs outside a transaction (it takes
// seconds and the daemon may be writing), the row and its event commit together afterwards.
#include "daemon/catalog/reflective_pair_store.h"

#include <cstdio>
#include <system_error>

#include "daemon/catalog/fused_ground_truth.h"
#include "daemon/catalog/progress.h"
#include "daemon/catalog/view_store.h"
#include "drivers/core/sha256.h"

namespace flarerig {
namespace {

struct SequenceState {
  RowId session_id = 0;
  std::string state;
};

Result<SequenceState> load_sequence_state(Catalog& catalog, RowId sequence_id) {
  auto st = catalog.db().prepare("SELECT session_id, state FROM view_sequence WHERE id = ?1");
  if (!st) return std::unexpected(st.error());
  st->bind(1, sequence_id);
  auto row = st->step();
  if (!row) return std::unexpected(row.error());
  if (*row) return SequenceState{st->column_int(0), st->column_text(1)};
  auto known = catalog.db().prepare(
      "SELECT coalesce(group_concat(id, ', '), '') FROM (SELECT id FROM view_sequence ORDER BY id) AS ids");
  if (!known) return std::unexpected(known.error());
  if (auto k = known->step(); !k) return std::unexpected(k.error());
  const std::string ids = known->column_text(0);
  return fail(ErrorCode::NotFound, "no multi-view sequence " + std::to_string(sequence_id) + " in the catalogue (" +
                                       (ids.empty() ? std::string("it has none") : "its sequences: " + ids) + ")");
}

Result<std::optional<ReflectivePairRow>> existing_pair(Catalog& catalog, RowId sequence_id,
                                                       RowId reference_capture_id) {
  auto all = list_reflective_pairs(catalog, sequence_id);
  if (!all) return std::unexpected(all.error());
  for (auto& p : *all)
    if (p.reference_capture_id == reference_capture_id) return std::optional<ReflectivePairRow>{std::move(p)};
  return std::optional<ReflectivePairRow>{};
}

Status insert_row(Catalog& catalog, RowId session_id, ReflectivePairRow& r) {
  auto tx = Transaction::begin(catalog.db());
  if (!tx) return std::unexpected(tx.error());
  auto st = catalog.db().prepare(
      "INSERT INTO reflective_pair(sequence_id, reference_capture_id, view_idx, fused_path, fused_sha256, "
      "support_path, support_sha256, "
      "report_path, report_sha256, views_fused, estimator, mean_support, unsupported_pixels, centre_x_px, centre_y_px, "
      "created_at) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)");
  if (!st) return std::unexpected(st.error());
  st->bind(1, r.sequence_id)
      .bind(2, r.reference_capture_id)
      .bind(3, r.view_idx)
      .bind(4, r.fused_path)
      .bind(5, r.fused_sha256);
  st->bind(6, r.support_path)
      .bind(7, r.support_sha256)
      .bind(8, r.report_path)
      .bind(9, r.report_sha256)
      .bind(10, r.views_fused);
  st->bind(11, r.estimator).bind(12, r.mean_support).bind(13, r.unsupported_pixels);
  st->bind(14, r.centre ? std::optional<double>(r.centre->x) : std::nullopt)
      .bind(15, r.centre ? std::optional<double>(r.centre->y) : std::nullopt);
  st->bind(16, r.created_at);
  if (auto s = st->run(); !s) return s;
  r.id = catalog.db().last_insert_id();
  nlohmann::json event = {{"reflective_pair_id", r.id},
                          {"sequence_id", r.sequence_id},
                          {"view_idx", r.view_idx},
                          {"fused_path", r.fused_path}};
  if (auto e = catalog.append_event(session_id, "reflective_pair", event.dump()); !e) return std::unexpected(e.error());
  return tx->commit();
}

// The files of a fusion whose row did not commit: nothing else names them, so they go; any that
// cannot be removed is named in the error, never left behind silently.
Error without_orphans(const std::filesystem::path& root, const std::vector<std::string>& paths, Error why) {
  std::string left;
  for (const auto& p : paths) {
    std::error_code ec;
    std::filesystem::remove(root / p, ec);
    if (ec) left += (left.empty() ? "" : ", ") + (root / p).string();
  }
  why.message =
      "the reflective pair was not catalogued: " + why.message +
      (left.empty() ? "; the files it wrote were removed" : "; these files it wrote could not be removed: " + left);
  return why;
}

}  // namespace

std::string fused_directory_name(RowId sequence_id) {
  char name[32];
  std::snprintf(name, sizeof name, "sequence-%04lld", static_cast<long long>(sequence_id));
  return name;
}

Result<CataloguedReflectivePair> catalog_reflective_pair(Catalog& catalog, RowId sequence_id,
                                                         std::optional<int> reference_view_idx,
                                                         const MultiviewFusionOptions& options) {
  const std::string seq = "sequence " + std::to_string(sequence_id);
  auto sequence = load_sequence_state(catalog, sequence_id);
  if (!sequence) return std::unexpected(sequence.error());
  if (sequence->state != "done")
    return fail(ErrorCode::BadInput,
                seq + " is " + sequence->state + ", not done: its ground truth is fused once every view is shot");
  auto views = accepted_views(catalog, sequence_id);
  if (!views) return std::unexpected(views.error());
  if (views->size() < 3)
    return fail(ErrorCode::BadInput,
                seq + " has " + std::to_string(views->size()) + " accepted view(s): fusion needs at least 3");
  const int wanted = reference_view_idx.value_or(views->at(views->size() / 2).view_idx);
  int reference = -1;
  for (size_t i = 0; i < views->size(); ++i)
    if ((*views)[i].view_idx == wanted) reference = static_cast<int>(i);
  if (reference < 0)
    // Views are named from 1 here, as in their file names (view-03-t1.png) and the session's prompts.
    return fail(ErrorCode::BadInput, "view " + std::to_string(wanted + 1) + " is not an accepted view of " + seq +
                                         " (views " + std::to_string(views->front().view_idx + 1) + " to " +
                                         std::to_string(views->back().view_idx + 1) + ")");
  const ViewRef& ref = (*views)[static_cast<size_t>(reference)];
  auto before = existing_pair(catalog, sequence_id, ref.capture_id);
  if (!before) return std::unexpected(before.error());
  if (*before)
    return fail(ErrorCode::BadInput, "view " + std::to_string(wanted + 1) + " of " + seq +
                                         " is already fused: reflective pair " + std::to_string((*before)->id) + " (" +
                                         (*before)->fused_path + "); a ground truth is never replaced");

  FusedGroundTruthRequest request;
  request.sequence = fused_directory_name(sequence_id);
  request.reference = reference;
  for (const auto& v : *views) {
    auto c = load_capture(catalog, v.capture_id);
    if (!c) return std::unexpected(c.error());
    request.view_paths.emplace_back(v.path);
    request.capture_ids.emplace_back(v.capture_id);
    request.settings.emplace_back(c->exposure);
  }
  auto written = write_fused_ground_truth(catalog.root(), request, options);
  if (!written) return std::unexpected(written.error());

  CataloguedReflectivePair out;
  ReflectivePairRow& r = out.row;
  r.sequence_id = sequence_id;
  r.reference_capture_id = ref.capture_id;
  r.view_idx = ref.view_idx;
  r.reference_path = ref.path;
  r.fused_path = written->fused_path.generic_string();
  r.support_path = written->support_path.generic_string();
  r.report_path = written->report_path.generic_string();
  const std::vector<std::string> files = {r.fused_path, r.support_path, r.report_path};
  std::string* hashes[] = {&r.fused_sha256, &r.support_sha256, &r.report_sha256};
  for (size_t i = 0; i < files.size(); ++i) {
    auto h = sha256_file(catalog.root() / files[i]);
    if (!h) return std::unexpected(without_orphans(catalog.root(), files, h.error()));
    *hashes[i] = *h;
  }
  const MultiviewFusion& f = written->fusion;
  r.views_fused = static_cast<int>(f.views.size());
  r.estimator = to_string(f.estimator);
  r.mean_support = f.mean_support;
  r.unsupported_pixels = f.unsupported_pixels;
  if (f.lens_source != "none") r.centre = f.lens.centre;
  r.created_at = utc_now_iso8601();
  if (auto s = insert_row(catalog, sequence->session_id, r); !s)
    return std::unexpected(without_orphans(catalog.root(), files, s.error()));
  out.fusion = std::move(written->fusion);
  return out;
}

Result<std::vector<ReflectivePairRow>> list_reflective_pairs(Catalog& catalog, std::optional<RowId> sequence_id) {
  auto st = catalog.db().prepare(
      "SELECT p.id, p.sequence_id, p.reference_capture_id, p.view_idx, c.path, p.fused_path, p.fused_sha256, "
      "p.support_path, p.support_sha256, "
      "p.report_path, p.report_sha256, p.views_fused, p.estimator, p.mean_support, p.unsupported_pixels, "
      "p.centre_x_px, p.centre_y_px, "
      "p.created_at FROM reflective_pair p JOIN capture c ON c.id = p.reference_capture_id WHERE ?1 IS NULL OR "
      "p.sequence_id = ?1 ORDER BY p.id");
  if (!st) return std::unexpected(st.error());
  st->bind(1, sequence_id);
  std::vector<ReflectivePairRow> out;
  for (;;) {
    auto row = st->step();
    if (!row) return std::unexpected(row.error());
    if (!*row) break;
    ReflectivePairRow r;
    r.id = st->column_int(0);
    r.sequence_id = st->column_int(1);
    r.reference_capture_id = st->column_int(2);
    r.view_idx = static_cast<int>(st->column_int(3));
    r.reference_path = st->column_text(4);
    r.fused_path = st->column_text(5);
    r.fused_sha256 = st->column_text(6);
    r.support_path = st->column_text(7);
    r.support_sha256 = st->column_text(8);
    r.report_path = st->column_text(9);
    r.report_sha256 = st->column_text(10);
    r.views_fused = static_cast<int>(st->column_int(11));
    r.estimator = st->column_text(12);
    r.mean_support = st->column_double(13);
    r.unsupported_pixels = st->column_int(14);
    if (!st->column_is_null(15)) r.centre = cv::Point2d(st->column_double(15), st->column_double(16));
    r.created_at = st->column_text(17);
    out.push_back(std::move(r));
  }
  return out;
}

nlohmann::json to_json(const ReflectivePairRow& r) {
  return {{"id", r.id},
          {"sequence_id", r.sequence_id},
          {"reference_capture_id", r.reference_capture_id},
          {"view_idx", r.view_idx},
          {"reference_path", r.reference_path},
          {"fused_path", r.fused_path},
          {"fused_sha256", r.fused_sha256},
          {"support_path", r.support_path},
          {"support_sha256", r.support_sha256},
          {"report_path", r.report_path},
          {"report_sha256", r.report_sha256},
          {"views_fused", r.views_fused},
          {"estimator", r.estimator},
          {"mean_support", r.mean_support},
          {"unsupported_pixels", r.unsupported_pixels},
          {"centre", r.centre ? nlohmann::json{{"x_px", r.centre->x}, {"y_px", r.centre->y}} : nlohmann::json(nullptr)},
          {"created_at", r.created_at}};
}

}  // namespace flarerig
