// Multi-view sequences in the catalogue (schema/0008_multiview.sql): the sequence (plan, state, cursor,
// reference view) and one row per take of a view (view index, take, slider position, sharpness).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct ViewSequenceRow {
  RowId id = 0, session_id = 0, scene_id = 0;
  std::string plan_json, state, cursor_json;
};

struct ViewTakeRow {
  RowId capture_id = 0, sequence_id = 0;
  int view_idx = 0, take = 0;
  std::optional<double> slider_mm;
  double sharpness = 0;
  bool accepted = false;
};

// Inserts the sequence (call inside the transaction that creates its session and scene).
Result<RowId> create_view_sequence(Catalog& catalog, RowId session_id, RowId scene_id, int views, double step_mm,
                                   const std::string& slider, const std::string& plan_json);
Status save_view_sequence_state(Catalog& catalog, RowId sequence_id, const std::string& state,
                                const std::string& cursor_json);
// The sequence whose session is still open (at most one per dataset root), if any.
Result<std::optional<ViewSequenceRow>> load_open_view_sequence(Catalog& catalog);
// A take of a view; an accepted take of view 0 becomes the sequence's reference view.
Status insert_view_take(Catalog& catalog, const ViewTakeRow& row);
// The accepted views of a sequence, in view order: capture id, path, view index, slider position.
struct ViewRef {
  RowId capture_id = 0;
  int view_idx = 0;
  std::string path;
  std::optional<double> slider_mm;
  int width = 0, height = 0;
  double focal_length_mm = 0;
};
Result<std::vector<ViewRef>> accepted_views(Catalog& catalog, RowId sequence_id);

}  // namespace flarerig
